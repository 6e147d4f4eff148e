"""Joint-space trajectories through waypoints, timed so that no joint exceeds its velocity limit.

Each segment between two waypoints is a straight line in joint space traversed at constant speed; its
duration is set by the joint that needs the longest time at ``speed_scale`` x its velocity limit, so all
joints start and stop together. Positions stay within the joint limits whenever the waypoints do (the
limit box is convex). Accelerations are not shaped: the segments are short (about 1 cm at the tool) and
the speeds low (quasi-static dressing, as the paper assumes).
"""
import numpy as np


class JointTrajectory:
    """Piecewise-linear joint motion starting at time 0; holds the last waypoint after ``duration``."""

    def __init__(self, waypoints, velocity_limits, speed_scale=1.0, min_segment_durations=None):
        """``min_segment_durations`` (K,) lets a caller slow segments further, e.g. to cap tool speed."""
        waypoints = np.atleast_2d(np.asarray(waypoints, float))
        velocity_limits = np.asarray(velocity_limits, float)
        if waypoints.shape[1] != velocity_limits.shape[0]:
            raise ValueError(f'waypoints have {waypoints.shape[1]} joints, velocity limits {velocity_limits.shape[0]}')
        if not 0.0 < speed_scale <= 1.0:
            raise ValueError(f'speed_scale must be in (0, 1], got {speed_scale}')
        if np.any(velocity_limits <= 0) or not np.all(np.isfinite(waypoints)):
            raise ValueError('velocity limits must be positive and waypoints finite')
        self.waypoints = waypoints
        self.max_velocity = velocity_limits * speed_scale
        steps = np.abs(np.diff(waypoints, axis=0))
        segment_durations = np.max(steps / self.max_velocity, axis=1) if len(steps) else np.zeros(0)
        if min_segment_durations is not None:
            segment_durations = np.maximum(segment_durations, np.asarray(min_segment_durations, float))
        self._times = np.concatenate([[0.0], np.cumsum(segment_durations)])

    @classmethod
    def hold(cls, joints, velocity_limits):
        return cls([joints], velocity_limits)

    @property
    def duration(self):
        return float(self._times[-1])

    @property
    def final(self):
        return self.waypoints[-1].copy()

    @property
    def times(self):
        """(K + 1,) when each waypoint is reached (0 for the first)."""
        return self._times.copy()

    def _segment(self, t):
        """Index k of the segment holding time t, and the fraction travelled along it."""
        k = int(np.searchsorted(self._times, t, side='right')) - 1
        k = min(max(k, 0), len(self._times) - 2)
        length = self._times[k + 1] - self._times[k]
        fraction = 1.0 if length <= 0 else (t - self._times[k]) / length
        return k, fraction

    def position(self, t):
        if len(self.waypoints) == 1 or t >= self.duration:
            return self.final
        if t <= 0:
            return self.waypoints[0].copy()
        k, fraction = self._segment(t)
        return self.waypoints[k] + fraction * (self.waypoints[k + 1] - self.waypoints[k])

    def velocity(self, t):
        if len(self.waypoints) == 1 or t >= self.duration or t < 0:
            return np.zeros(self.waypoints.shape[1])
        k, _ = self._segment(t)
        length = self._times[k + 1] - self._times[k]
        if length <= 0:
            return np.zeros(self.waypoints.shape[1])
        return (self.waypoints[k + 1] - self.waypoints[k]) / length

    def finished(self, t):
        return t >= self.duration
