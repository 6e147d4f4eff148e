"""The robot's own stop rules (no ROS). They hold whatever the planner does, or when there is no planner.

- e-stop: while asserted the robot halts and refuses every target. Releasing it resumes nothing: the robot
  stays where it stopped until a new target arrives.
- halt: stop the current motion where the arms are now. A halt is never checked against anything, because
  a stop must always go through, and halting a robot at rest changes nothing.
- dead-man: a motion in progress is halted once neither a target nor a heartbeat has arrived for
  ``deadman_timeout_s``: a planner that died mid-motion cannot leave the arm moving.
- target age: a target whose stamp is more than ``max_target_age_s`` before the moment the robot would start
  it is refused (it was planned from a world that has moved on since); so is one stamped that far in the
  future (the clocks disagree) or not stamped at all.
"""
import collections
import threading
from dataclasses import dataclass

ESTOP_REFUSAL = 'e-stop asserted: every target is refused until it is released'


@dataclass(frozen=True)
class StopConfig:
    max_target_age_s: float = 1.0
    deadman_timeout_s: float = 1.0

    def __post_init__(self):
        if not self.max_target_age_s > 0 or not self.deadman_timeout_s > 0:
            raise ValueError(f'max_target_age_s and deadman_timeout_s must be > 0, got {self.max_target_age_s} '
                             f'and {self.deadman_timeout_s}')


def target_age_refusal(stamp_ns, now_ns, max_age_s):
    """Why a target stamped ``stamp_ns`` may not start at ``now_ns`` (both ns on the same clock), or None."""
    if stamp_ns is None or int(stamp_ns) <= 0:
        return 'target is not stamped (header.stamp 0): stamp it with the time of the data it was planned from'
    age_s = (int(now_ns) - int(stamp_ns)) * 1e-9
    if age_s > max_age_s:
        return f'target is {age_s:.3f} s old (max_target_age_s {max_age_s:g} s)'
    if age_s < -max_age_s:
        return (f'target is stamped {-age_s:.3f} s in the future (max_target_age_s {max_age_s:g} s): '
                'the sender\'s clock disagrees with the robot\'s')
    return None


def deadman_reason(moving, last_alive_s, now_s, timeout_s):
    """Why a motion must be halted now for want of a sign of life from the commander, or None."""
    if not moving or last_alive_s is None:
        return None
    silent_s = now_s - last_alive_s
    if silent_s > timeout_s:
        return f'dead-man: no target or heartbeat for {silent_s:.2f} s (deadman_timeout_s {timeout_s:g} s)'
    return None


class FirstCopies:
    """Passes each sample of a stop input once. A stop input is subscribed twice, reliable and best effort, so
    that a publisher of either kind is heard (a reliable subscription never matches a best-effort publisher);
    a reliable publisher's samples then come on both. A sample is known by its publisher's source timestamp and
    publication sequence number; one without them is always passed (a stop repeated does no harm)."""

    def __init__(self, remembered=64):
        self._seen = collections.deque(maxlen=remembered)
        self._lock = threading.Lock()

    def first(self, source_timestamp_ns, sequence_number):
        if not source_timestamp_ns:
            return True
        key = (int(source_timestamp_ns), sequence_number)
        with self._lock:
            if key in self._seen:
                return False
            self._seen.append(key)
            return True
