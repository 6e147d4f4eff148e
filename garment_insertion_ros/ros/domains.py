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

# Fast DDS derives UDP ports from the domain id; 1..200 stays clear of the default 0 and the upper end.
DOMAIN_RANGE = range(1, 201)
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
