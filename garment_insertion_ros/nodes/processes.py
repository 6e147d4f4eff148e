"""Starting the package's nodes as separate processes (no ``ros2 launch`` on PyPI): used by the demo, the
pipeline benchmark and the integration tests.

Every node runs ``sys.executable -m garment_insertion_ros.nodes.<name>`` (the venv's python, whose ROS
wheels set up their libraries at start-up) in its own process group, with ROS_DOMAIN_ID set, its output
in ``<log_dir>/<name>.log``. ``stop`` asks politely (SIGINT, like Ctrl-C), then insists (SIGTERM, SIGKILL);
``kill`` is the fault injection (SIGKILL, no clean-up). Children also get SIGTERM when this process dies
for any reason (Linux parent-death signal), so a demo or benchmark killed by ``timeout`` or a crash never
leaves orphan nodes commanding the robot.
"""
import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


_PR_SET_PDEATHSIG = 1


def _terminate_with_parent():
    """preexec_fn: ask the kernel to send SIGTERM to the child when its parent dies (Linux only)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass  # not Linux: the parent's own stop_all is the only clean-up


def ros_args(parameters=None, remaps=None):
    """``--ros-args -p name:=value ... -r from:=to ...``; bools and lists in YAML spelling."""
    args = ['--ros-args']
    for name, value in (parameters or {}).items():
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        args += ['-p', f'{name}:={value}']
    for source, target in (remaps or {}).items():
        args += ['-r', f'{source}:={target}']
    return args if len(args) > 1 else []


class NodeProcesses:
    def __init__(self, domain_id, log_dir, extra_env=None):
        self.domain_id = int(domain_id)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id), PYTHONUNBUFFERED='1', **(extra_env or {}))
        self.processes = {}
        self._logs = {}

    def start(self, name, module=None, parameters=None, remaps=None, args=()):
        """Start ``garment_insertion_ros.nodes.<module or name>`` as process ``name``; returns the Popen."""
        if name in self.processes and self.processes[name].poll() is None:
            raise RuntimeError(f'process {name} is already running (pid {self.processes[name].pid})')
        command = [sys.executable, '-m', f'garment_insertion_ros.nodes.{module or name}', *args,
                   *ros_args(parameters, remaps)]
        log = open(self.log_dir / f'{name}.log', 'ab')
        log.write(f'$ {" ".join(command)}\n'.encode())
        log.flush()
        self._logs[name] = log
        self.processes[name] = subprocess.Popen(command, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL, start_new_session=True,
                                                preexec_fn=_terminate_with_parent)
        return self.processes[name]

    def alive(self, name):
        process = self.processes.get(name)
        return process is not None and process.poll() is None

    def returncode(self, name):
        return self.processes[name].poll()

    def kill(self, name):
        """SIGKILL: the process dies without any clean-up, like a crash."""
        process = self.processes[name]
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=10)

    def stop(self, name, timeout_s=10.0):
        """SIGINT, then SIGTERM, then SIGKILL, each given a share of ``timeout_s``; returns the exit code."""
        process = self.processes.get(name)
        if process is None:
            return None
        for sig, share in ((signal.SIGINT, 0.6), (signal.SIGTERM, 0.3), (signal.SIGKILL, 0.1)):
            if process.poll() is not None:
                break
            try:
                os.killpg(process.pid, sig)
            except ProcessLookupError:
                break
            try:
                process.wait(timeout=max(timeout_s * share, 0.5))
            except subprocess.TimeoutExpired:
                continue
        log = self._logs.pop(name, None)
        if log:
            log.close()
        return process.poll()

    def stop_all(self, timeout_s=10.0):
        """Stop every process (in reverse start order); {name: exit code}."""
        return {name: self.stop(name, timeout_s) for name in reversed(list(self.processes))}

    def log_text(self, name):
        path = self.log_dir / f'{name}.log'
        return path.read_text(errors='replace') if path.exists() else ''

    def log_tails(self, names, lines=15):
        """The last ``lines`` lines of each named process's log, under a header per process: what a user
        needs to see when a node died (a refused parameter, a traceback) without opening the files."""
        return '\n'.join(f'--- {name} log (last lines):\n' + '\n'.join(self.log_text(name).splitlines()[-lines:])
                         for name in names)


def wait_until(predicate, timeout_s, period_s=0.05):
    """Poll ``predicate`` until it is truthy (returns its value) or ``timeout_s`` passes (returns None)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            return None
        time.sleep(period_s)
