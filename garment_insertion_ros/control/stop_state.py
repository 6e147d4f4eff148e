"""The planner's side of a stop (no ROS): e-stop, restart and what may still be published.

- An e-stop (the ``emergency_stop`` topic or the planner's service) bumps an episode counter, so a decision
  still in flight belongs to the stopped episode and is never published; the planner then asks the robot
  to halt, never guard-checked, and repeats it every cycle until the robot reports itself halted.
- A restart is refused while the ``emergency_stop`` topic still says true; it bumps the counter too, and the
  new episode starts in the planner's own thread (which alone calls the controller).
- ``publishing(episode_id)`` holds the lock a stop takes: a target goes out only if no stop or restart came
  after the cycle that planned it began.
"""
import threading
from contextlib import contextmanager


class PlannerStops:
    def __init__(self):
        self._lock = threading.Lock()
        self.episode_id = 0
        self.estopped = False
        self.reason = None
        self.asserted = False          # the emergency_stop topic's last value
        self.restart_pending = False
        self.halt_confirmed = True
        self.halts_sent = 0

    def estop(self, why):
        """Stop: returns True for the first of a run of stops (the one to log)."""
        with self._lock:
            first = not self.estopped
            self.estopped, self.reason = True, why
            self.episode_id += 1
            self.halt_confirmed = False
        return first

    def restart(self):
        """(accepted, message)."""
        if self.asserted:
            return False, 'refused: emergency_stop is still True; publish False first'
        with self._lock:
            self.estopped, self.reason = False, None
            self.episode_id += 1
            self.restart_pending = True
        return True, 'restarted'

    def begin_cycle(self):
        """(restart requested since the last cycle, the episode id a target of this cycle must carry)."""
        with self._lock:
            restart, self.restart_pending = self.restart_pending, False
            return restart, self.episode_id

    def halt_needed(self, motion):
        """While stopped: True until the robot's motion status says halted and not moving."""
        if self.halt_confirmed:
            return False
        if motion is not None and motion.get('halted') and motion.get('phase') != 'moving':
            self.halt_confirmed = True
            return False
        return True

    def halt_sent(self):
        self.halts_sent += 1

    @contextmanager
    def publishing(self, episode_id):
        """``with stops.publishing(id) as allowed:`` publish only when ``allowed``; no stop can come between."""
        with self._lock:
            yield not self.estopped and episode_id == self.episode_id
