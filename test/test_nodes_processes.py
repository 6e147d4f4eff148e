"""Node processes never outlive the demo/benchmark that started them, even when it is SIGKILLed."""
import os
import signal
import subprocess
import sys
import textwrap
import time


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as f:  # a zombie waiting for its reaper counts as gone
        return f.read().split(')')[-1].split()[0] != 'Z'


def test_children_die_when_the_parent_is_killed(tmp_path, ros_domain_id):
    parent_code = textwrap.dedent(f'''
        import sys, time
        from garment_insertion_ros.nodes.processes import NodeProcesses
        procs = NodeProcesses({ros_domain_id}, {str(tmp_path)!r})
        child = procs.start('perception_node')
        print(child.pid, flush=True)
        time.sleep(120)
    ''')
    parent = subprocess.Popen([sys.executable, '-c', parent_code], stdout=subprocess.PIPE, text=True)
    child_pid = int(parent.stdout.readline())
    assert _alive(child_pid)
    parent.send_signal(signal.SIGKILL)  # no clean-up code can run in the parent
    parent.wait(timeout=10)
    deadline = time.monotonic() + 30
    while _alive(child_pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    if _alive(child_pid):
        os.kill(child_pid, signal.SIGKILL)
        raise AssertionError('node process outlived its killed parent')


def test_log_tails_show_why_a_node_exited(tmp_path, ros_domain_id):
    from garment_insertion_ros.nodes.processes import NodeProcesses, wait_until
    procs = NodeProcesses(ros_domain_id, tmp_path)
    try:
        procs.start('fake_robot_node', parameters={'camera_rate_hz': 5})   # an int for a float parameter
        assert wait_until(lambda: not procs.alive('fake_robot_node'), timeout_s=60)
        assert procs.returncode('fake_robot_node') != 0
        tails = procs.log_tails(['fake_robot_node'], lines=5)
        assert tails.startswith('--- fake_robot_node log (last lines):\n')
        assert "camera_rate_hz" in tails and 'DOUBLE' in tails
        assert len(tails.splitlines()) <= 6
    finally:
        procs.stop_all()


def test_ctrl_c_while_a_node_is_still_setting_up_exits_0_without_a_traceback(processes):
    """The dynamics_node logs its loaded checkpoint before it has made its publishers and worker processes:
    Ctrl-C then lets the set-up finish and stops the node, a normal stop, not a failure."""
    node = processes.script('dynamics_node')
    node.wait_for_line('loaded .*argcn', 120)
    time.sleep(0.3)
    code = node.stop(signal.SIGINT, timeout_s=60)
    assert code == 0 and 'Traceback' not in node.output, node.output
