"""Pure health checks for the planner and the nodes: input staleness, reply timeouts, gripper tracking,
step gating, and a rate-limited logger. No rclpy here: times are plain float seconds, so every rule is
unit-testable with a fake clock.

A check returns ``None`` when healthy or a one-line reason that tells the operator what is wrong and which
limit was crossed; the planner holds while any reason is present and resumes by itself once all are gone.
"""
import time
from dataclasses import dataclass

import numpy as np


def staleness_reason(what, last_stamp_s, now_s, max_age_s):
    """Why ``what`` (last received at ``last_stamp_s``, None = never) is not fresh enough, or None."""
    if last_stamp_s is None:
        return f'no {what} received yet'
    age = now_s - last_stamp_s
    if age > max_age_s:
        return f'{what} is {age:.2f} s old (max_age {max_age_s:.2f} s)'
    return None


# A stamp this far from the clock of the node receiving it is not latency but another clock.
CLOCK_MISMATCH_S = 10.0


def clock_mismatch_reason(what, stamp_ns, received_s, limit_s=CLOCK_MISMATCH_S):
    """Why ``what``'s stamp cannot stand for the moment it was received (``received_s``, on this node's
    clock), or None: a target stamped with it would be refused by the robot as too old or from the future."""
    if stamp_ns is None or received_s is None:
        return None
    lag_s = received_s - stamp_ns * 1e-9
    if abs(lag_s) <= limit_s:
        return None
    side = 'behind' if lag_s > 0 else 'ahead of'
    return (f"{what} is stamped {abs(lag_s):.0f} s {side} this node's clock (a bag played without "
            f'publish_clock and use_sim_time, or clocks not synchronised): the robot would refuse targets '
            f'stamped with it')


def gripper_tracking_error(measured, commanded):
    """Largest distance (metres) between a measured and a commanded gripper position, (2, 3) each."""
    measured = np.asarray(measured, dtype=float).reshape(-1, 3)
    commanded = np.asarray(commanded, dtype=float).reshape(-1, 3)
    return float(np.linalg.norm(measured - commanded, axis=1).max())


def tracking_reason(measured, commanded, tolerance_m, seconds_since_command, motion_timeout_s):
    """Why the grippers disagree with the last command, or None.

    The robot gets ``motion_timeout_s`` to reach a target; only after that does a remaining error above
    ``tolerance_m`` count (a target refused or blocked by the robot, a collision, a slipping arm).
    """
    if commanded is None or measured is None or seconds_since_command <= motion_timeout_s:
        return None
    error = gripper_tracking_error(measured, commanded)
    if error > tolerance_m:
        return (f'gripper is {error * 1000:.1f} mm from the last command {seconds_since_command:.1f} s after '
                f'it was sent (tracking_tolerance {tolerance_m * 1000:.1f} mm)')
    return None


def finite_reason(what, array):
    """Why ``array`` is unusable (empty, NaN/inf), or None."""
    array = np.asarray(array)
    if array.size == 0:
        return f'{what} is empty'
    if not np.isfinite(array).all():
        bad = int((~np.isfinite(array)).sum())
        return f'{what} holds {bad} NaN/inf values'
    return None


@dataclass
class StepGate:
    """Decides when the next planning step may start after a command: the grippers have arrived within
    ``arrival_tolerance_m`` of the command and an observation taken at least ``settle_time_s`` after the
    arrival has come in (so the planner never plans from a frame of the cloth still in motion)."""

    arrival_tolerance_m: float
    settle_time_s: float = 0.0
    command: np.ndarray = None
    command_time_s: float = None
    arrival_time_s: float = None

    def commanded(self, targets, now_s):
        self.command = np.asarray(targets, dtype=float).reshape(2, 3).copy()
        self.command_time_s = now_s
        self.arrival_time_s = None

    def clear(self):
        self.command = self.command_time_s = self.arrival_time_s = None

    def seconds_since_command(self, now_s):
        return 0.0 if self.command_time_s is None else now_s - self.command_time_s

    def ready(self, measured_grippers, observation_stamp_s, now_s):
        """True when a new step may be planned."""
        if self.command is None:
            return True
        if self.arrival_time_s is None:
            if measured_grippers is None or \
                    gripper_tracking_error(measured_grippers, self.command) > self.arrival_tolerance_m:
                return False
            self.arrival_time_s = now_s
        return observation_stamp_s is not None and observation_stamp_s > self.arrival_time_s + self.settle_time_s


# What SettledGate.waiting_for says while the robot is at rest and no opening observed since came in.
WAITING_FOR_OPENING = 'an opening observed after the robot settled'


@dataclass
class SettledGate:
    """Lock-step with a robot that says when it is at rest (the fake robot's /robot/motion_status): a step
    is planned only from an opening and gripper poses stamped at or after the moment the robot reported
    itself settled (arms and cloth at rest) after executing the last command - before the first command,
    after it reported itself settled at all. So the planner never plans from an observation that predates
    the end of its previous motion, and the same seed gives the same observations and decisions however
    the processes are scheduled.

    A command given with ``arrival_only`` (a move that follows a moving body, done offline without settling
    the cloth: ``InsertionEnv.follow_grippers``) needs the arms to have arrived, not the cloth to be at rest:
    a moving body keeps the cloth from settling, and the next follow move would wait for seconds behind it.

    ``motion`` is the robot's latest status dict: ``phase`` ('moving', 'settling', 'idle'), ``settled``
    (bool), ``stamp_ns`` (when that state began), ``last_command_stamp_ns`` (the header stamp of the last
    target it accepted). Stamps are integer ns."""

    command_stamp_ns: int = None
    arrival_only: bool = False

    def commanded(self, stamp_ns, arrival_only=False):
        self.command_stamp_ns = int(stamp_ns)
        self.arrival_only = bool(arrival_only)

    def clear(self):
        self.command_stamp_ns = None
        self.arrival_only = False

    def waiting_for(self, motion, opening_stamp_ns, grippers_stamp_ns):
        """None when a step may be planned, else what the planner still waits for (a short phrase)."""
        if motion is None:
            return 'the robot motion status'
        if self.command_stamp_ns is not None and motion.get('last_command_stamp_ns') != self.command_stamp_ns:
            return 'the robot to execute the last command'
        arrived = self.arrival_only and self.command_stamp_ns is not None and motion.get('phase') == 'settling'
        if not motion.get('settled') and not arrived:
            return f"the robot to settle ({motion.get('phase', 'not settled')})"
        since = motion.get('stamp_ns')
        if since is None:
            return 'a robot motion status with a stamp'
        if opening_stamp_ns is None or opening_stamp_ns < since:
            return WAITING_FOR_OPENING
        if grippers_stamp_ns is None or grippers_stamp_ns < since:
            return 'gripper poses measured after the robot settled'
        return None


class ReplyDeadline:
    """Tracks whether a request/reply peer (the dynamics_node) is answering within its timeout.

    ``failed(reason)`` after a missed or bad reply makes ``reason()`` report it until the next good reply.
    """

    def __init__(self, what, timeout_s):
        self.what = what
        self.timeout_s = timeout_s
        self._failure = None

    def succeeded(self):
        self._failure = None

    def failed(self, detail):
        self._failure = detail

    def timed_out(self, waited_s):
        self.failed(f'no {self.what} reply within {self.timeout_s:.2f} s (waited {waited_s:.2f} s)')

    def reason(self):
        return self._failure


# rclpy remembers the severity of each call site (file and line) and raises ValueError when one site logs
# at two severities; RateLimitedLoggers of different severities therefore emit from different lines.
def _emit_debug(log_fn, message):
    log_fn(message)


def _emit_info(log_fn, message):
    log_fn(message)


def _emit_warning(log_fn, message):
    log_fn(message)


def _emit_error(log_fn, message):
    log_fn(message)


def _emit_fatal(log_fn, message):
    log_fn(message)


_EMITTERS = {'debug': _emit_debug, 'info': _emit_info, 'warning': _emit_warning, 'warn': _emit_warning,
             'error': _emit_error, 'fatal': _emit_fatal}


class RateLimitedLogger:
    """Logs each kind of message at most once per ``period_s``; repeats in between are counted and the
    count is appended to the next line that gets through, so a flood of bad input costs one log line a
    period instead of one per message, and nothing is hidden.

    ``log_fn`` takes one string (e.g. ``node.get_logger().error``); ``key`` groups repeats (e.g.
    'depth size'); ``clock`` returns seconds (monotonic by default).
    """

    def __init__(self, log_fn, period_s=2.0, clock=time.monotonic):
        self._log = log_fn
        self._emit = _EMITTERS.get(getattr(log_fn, '__name__', ''), _emit_info)
        self.period_s = period_s
        self._clock = clock
        self._last = {}
        self._suppressed = {}

    def __call__(self, key, message):
        """Log ``message`` unless ``key`` was logged less than period_s ago; returns whether it logged."""
        now = self._clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        suppressed = self._suppressed.pop(key, 0)
        if suppressed:
            message = f'{message} ({suppressed} more like this in the last {now - last:.1f} s)'
        self._last[key] = now
        self._emit(self._log, message)
        return True

    def suppressed(self, key):
        return self._suppressed.get(key, 0)
