"""A ROS_DOMAIN_ID that no other user of this machine (a test, a benchmark, a demo of another run) holds.

Each domain is claimed with an exclusive flock on a file under the temp dir; the kernel releases the lock
when the holder exits, so a crashed run never leaks domains. Two systems of nodes on one domain talk to
each other (two robots answering one planner, two dynamics_nodes replying), which ruins any measurement:
the pipeline benchmark claims its domain here unless it is given one.

A claimed domain starts without the shared-memory ports that dead processes left on it (ros/shared_memory.py).
"""
import fcntl
import os
import random
import tempfile
from pathlib import Path

from garment_insertion_ros.ros.shared_memory import remove_stale_ports

# Fast DDS listens on UDP port 7400 + 250 * domain + 10 + 2 * participant + (0 discovery, 1 data) (RTPS
# 9.6.1.1); under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST it looks for participants 0..31. A port inside the
# kernel's ephemeral range can be taken first by any socket's outgoing port, and a participant started
# late then misses discovery; so only domains whose ports all lie below that range are claimed (on Linux's
# default range, 1..101, the range the ROS 2 documentation calls safe). 0 is left to users' own stacks.
PARTICIPANTS = 32
EPHEMERAL_PORTS_FILE = Path('/proc/sys/net/ipv4/ip_local_port_range')


def highest_port(domain_id, participants=PARTICIPANTS):
    return 7400 + 250 * domain_id + 10 + 2 * (participants - 1) + 1


def ephemeral_port_floor(path=EPHEMERAL_PORTS_FILE):
    """The kernel's lowest ephemeral port (Linux's default, 32768, where it cannot be read)."""
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def safe_domain_range(port_floor=None):
    port_floor = ephemeral_port_floor() if port_floor is None else port_floor
    last = 1
    while last < 232 and highest_port(last + 1) < port_floor:
        last += 1
    return range(1, last + 1)


DOMAIN_RANGE = safe_domain_range()
LOCK_DIR = Path(tempfile.gettempdir()) / 'garment_insertion_ros_domains'


class DomainLease:
    def __init__(self, domain_id, lock_file):
        self.domain_id = domain_id
        self._lock_file = lock_file

    def release(self):
        if self._lock_file is not None:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()
            self._lock_file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.release()
        return False


def claim_domain():
    """Lease a free domain id, starting at a random one so parallel runs rarely contend."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = list(DOMAIN_RANGE)
    start = random.SystemRandom().randrange(len(candidates))
    for candidate in candidates[start:] + candidates[:start]:
        lock_file = open(LOCK_DIR / f'{candidate}.lock', 'a')
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock_file.close()
            continue
        lock_file.write(f'{os.getpid()}\n')
        lock_file.flush()
        remove_stale_ports(candidate)
        return DomainLease(candidate, lock_file)
    raise RuntimeError(f'every ROS domain in {DOMAIN_RANGE} is held by other runs')
