"""Fast DDS shared-memory ports left behind by processes that died without closing them.

A process killed with SIGKILL (a crash, a watchdog, the fault tests) leaves its shared-memory ports in
/dev/shm: ``fastrtps_port<N>`` (``fastdds_port<N>`` in newer Fast DDS), a lock file ``..._el`` (``_sl`` for
a shared port) that a live listener holds locked, and the named semaphore ``sem.<port>_mutex``, possibly left
locked. A later participant that gets the same port number (port numbers are derived from the domain id and a
participant index) can then exchange data in one direction only; Fast DDS tracks this as a known problem
after a crash and ships ``fastdds shm clean`` (not in the pip wheels) to remove such files.

``remove_stale_ports(domain_id)`` does what that tool does for one domain's ports: it removes each port whose
lock files nobody holds. Call it only while holding the domain (``ros/domains.py``), before the first
participant of that domain starts, so that no live process of the domain can be using the files.
"""
import fcntl
import os
import re
from pathlib import Path

SHM_DIR = Path('/dev/shm')
# Fast DDS's port mapping (RTPS 9.6.1.1): every port of domain d lies in [PB + DG * d, PB + DG * (d + 1)).
PORT_BASE, DOMAIN_GAIN = 7400, 250
PORT_FILE = re.compile(r'^(fastrtps|fastdds)_port(\d+)$')
LOCK_SUFFIXES = ('_el', '_sl')


def domain_of_port(port):
    return (port - PORT_BASE) // DOMAIN_GAIN if port >= PORT_BASE else None


def _is_locked(path):
    """True when another open file holds an flock on ``path`` (a live Fast DDS listener)."""
    try:
        with open(path, 'ab') as handle:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(handle, fcntl.LOCK_UN)
        return False
    except OSError:
        return True


def stale_ports(domain_id, shm_dir=SHM_DIR):
    """Names of the port files of ``domain_id`` in ``shm_dir`` whose lock files no live process holds."""
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return []
    stale = []
    for name in sorted(names):
        match = PORT_FILE.match(name)
        if not match or domain_of_port(int(match.group(2))) != domain_id:
            continue
        locks = [Path(shm_dir) / f'{name}{suffix}' for suffix in LOCK_SUFFIXES]
        if not any(lock.exists() and _is_locked(lock) for lock in locks):
            stale.append(name)
    return stale


def remove_stale_ports(domain_id, shm_dir=SHM_DIR):
    """Remove the stale ports of ``domain_id`` (segment, lock files, semaphore); returns the ports removed."""
    removed = stale_ports(domain_id, shm_dir)
    for name in removed:
        for file_name in (name, *(name + suffix for suffix in LOCK_SUFFIXES), f'sem.{name}_mutex'):
            try:
                os.remove(Path(shm_dir) / file_name)
            except OSError:
                pass        # already gone, or not ours to remove: Fast DDS reports it if it matters
    return removed
