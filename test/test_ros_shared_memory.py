"""Fast DDS shared-memory ports of dead processes are removed from a claimed domain; live ones are kept."""
import fcntl
import os
import signal
import subprocess
import sys
import time

from garment_insertion_ros.ros.shared_memory import (PORT_FILE, SHM_DIR, domain_of_port, remove_stale_ports,
                                                     stale_ports)
from helpers.polling import wait_until

PARTICIPANT = '''
import rclpy, sys, time
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node('shm_holder')
node.create_publisher(__import__('std_msgs.msg', fromlist=['String']).String, 'chatter', 10)
print('up', flush=True)
time.sleep(600)
'''


def _port_files(shm_dir, domain_id):
    matches = (PORT_FILE.match(name) for name in os.listdir(shm_dir))
    return sorted(m.group(0) for m in matches if m and domain_of_port(int(m.group(2))) == domain_id)


def test_ports_whose_lock_nobody_holds_are_removed_with_their_lock_files_and_semaphore(tmp_path):
    domain = 7
    base = 7400 + 250 * domain
    for port in (base + 11, base + 13, base + 15):
        (tmp_path / f'fastrtps_port{port}').write_bytes(b'x')
        (tmp_path / f'sem.fastrtps_port{port}_mutex').write_bytes(b'x')
    (tmp_path / f'fastrtps_port{base + 11}_el').write_bytes(b'')      # lock file, nobody holds it
    (tmp_path / f'fastrtps_port{base + 13}_el').write_bytes(b'')      # held below: a live listener
    (tmp_path / f'fastrtps_port{base + 250 + 11}').write_bytes(b'x')  # the next domain's
    (tmp_path / 'fastrtps_0123456789abcdef').write_bytes(b'x')        # a segment, not a port
    with open(tmp_path / f'fastrtps_port{base + 13}_el', 'ab') as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        removed = remove_stale_ports(domain, tmp_path)
    assert removed == [f'fastrtps_port{base + 11}', f'fastrtps_port{base + 15}']
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([
        f'fastrtps_port{base + 13}', f'fastrtps_port{base + 13}_el', f'sem.fastrtps_port{base + 13}_mutex',
        f'fastrtps_port{base + 250 + 11}', 'fastrtps_0123456789abcdef'])


def test_a_missing_directory_has_no_stale_ports(tmp_path):
    assert stale_ports(3, tmp_path / 'absent') == []


def test_the_ports_of_a_participant_killed_with_sigkill_are_stale_and_a_live_ones_are_not(ros_domain_id):
    child = subprocess.Popen([sys.executable, '-c', PARTICIPANT, str(ros_domain_id)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == 'up'
        live = wait_until(lambda: _port_files(SHM_DIR, ros_domain_id), 10, message='the participant opening ports')
        assert stale_ports(ros_domain_id) == [], f'a live participant\'s ports counted as stale: {live}'
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    time.sleep(0.2)
    left = _port_files(SHM_DIR, ros_domain_id)
    assert left, 'SIGKILL left no port behind: nothing to clean (Fast DDS changed?)'
    assert stale_ports(ros_domain_id) == left
    remove_stale_ports(ros_domain_id)
    assert _port_files(SHM_DIR, ros_domain_id) == []
