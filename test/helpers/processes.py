"""Child processes for tests: the venv's Python or the package's executables, with their output collected.

The ROS wheels set LD_LIBRARY_PATH through a .pth bootstrapper that re-executes Python, so children must
be started with the venv's own interpreter (sys.executable) or the package's executables, not a bare python.
"""
import os
import queue
import re
import signal
import subprocess
import sys
import sysconfig
import threading
import time
from pathlib import Path

from garment_insertion_ros.ros.paths import installed_executable

SCRIPTS_DIR = Path(sysconfig.get_path('scripts'))


def executable(name):
    """The package's executable ``name`` (a node or 'garment-insertion'): where ``ros2 run`` finds it
    when a colcon install is sourced (<prefix>/lib/garment_insertion_ros/, through the ament index),
    else the console script pip put in the venv's bin/."""
    return installed_executable(name) or SCRIPTS_DIR / name


class ManagedProcess:
    """A child whose merged stdout/stderr is read line by line on a thread (so it never blocks)."""

    def __init__(self, argv, env=None, cwd=None):
        self.argv = [str(a) for a in argv]
        self.popen = subprocess.Popen(self.argv, env=env, cwd=cwd, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True, bufsize=1)
        self.lines = []
        self._new_lines = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stdout:
            self.lines.append(line.rstrip('\n'))
            self._new_lines.put(line)
        self._new_lines.put(None)

    @property
    def output(self):
        return '\n'.join(self.lines)

    def wait_for_line(self, pattern, timeout_s=60.0):
        """The first output line matching regex ``pattern`` (seen before or after the call)."""
        regex = re.compile(pattern)
        for line in list(self.lines):
            if regex.search(line):
                return line
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise AssertionError(f'no line matching {pattern!r} within {timeout_s} s from '
                                     f'{self.argv}; output so far:\n{self.output}')
            try:
                line = self._new_lines.get(timeout=remaining)
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError(f'{self.argv} exited (rc={self.popen.wait()}) without a line matching '
                                     f'{pattern!r}; output:\n{self.output}')
            if regex.search(line):
                return line.rstrip('\n')

    def wait(self, timeout_s=60.0):
        """Exit code; AssertionError (with the output) if it does not exit in time."""
        try:
            code = self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.argv} still running after {timeout_s} s; output:\n{self.output}') from None
        self._reader.join(timeout=5.0)
        return code

    def stop(self, signum=signal.SIGINT, timeout_s=30.0):
        """Send ``signum`` and wait for the exit code."""
        if self.popen.poll() is None:
            self.popen.send_signal(signum)
        return self.wait(timeout_s)

    def kill(self):
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait()


class ProcessFactory:
    """Starts children with a shared environment and kills whatever is still running at teardown."""

    def __init__(self, env=None):
        self.env = dict(os.environ if env is None else env)
        self._processes = []
        # A shell starts background jobs (`make test &`, nohup ... &) with SIGINT ignored, and children inherit
        # that: a Python child then never sees Ctrl-C, and the tests that press it would fail for how the
        # suite was launched. A handler here (not an ignore) is reset to the default in each child at exec.
        if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
            signal.signal(signal.SIGINT, signal.default_int_handler)

    def python(self, *args, cwd=None):
        """``sys.executable *args`` (e.g. '-c', code or a script path)."""
        return self._start([sys.executable, *args], cwd)

    def command(self, program, *args, cwd=None):
        """Any program (a path) with arguments."""
        return self._start([program, *args], cwd)

    def script(self, name, *args, cwd=None):
        """An executable of the package (e.g. 'garment-insertion', 'mpc_node'): see ``executable``."""
        return self._start([executable(name), *args], cwd)

    def _start(self, argv, cwd):
        process = ManagedProcess(argv, env=self.env, cwd=cwd)
        self._processes.append(process)
        return process

    def cleanup(self, grace_s=5.0):
        """Stop every child still running: Ctrl-C first, so that a node shuts down and Fast DDS removes its
        shared-memory segment and ports (a killed one leaves them in /dev/shm, and the next participant on its
        domain opens the same ports: eProsima/Fast-DDS#5053 and #5469 report samples delayed or lost after
        that), then SIGKILL for any still running after ``grace_s``."""
        running = [process for process in self._processes if process.popen.poll() is None]
        for process in running:
            process.popen.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for process in running:
            try:
                process.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for process in running:
            process.kill()

    def report(self, lines=40):
        """The last ``lines`` of every child's output, with how it ended: what a failed test needs to say."""
        parts = []
        for process in self._processes:
            name = ' '.join(Path(a).name for a in process.argv[:3])
            parts.append(f'--- {name} (exit code {process.popen.poll()}) ---\n' + '\n'.join(process.lines[-lines:]))
        return '\n'.join(parts)
