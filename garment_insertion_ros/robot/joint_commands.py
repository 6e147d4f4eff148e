"""Joint trajectories per arm controller, as ros2_control's joint_trajectory_controller takes them (no ROS).

Both directions of that interface:

- out (the bridge to a real arm): ``arm_points`` cuts one arm's part out of a planned 14-joint
  trajectory as the points of a trajectory_msgs/JointTrajectory (positions, velocities, time_from_start);
- in (the fake robot standing in for the controllers): ``arm_trajectory`` checks an ``ArmCommand`` against
  the arm's joints and limits and times it within the velocity limits, and ``ArmsTrajectory`` runs the two
  arms' trajectories side by side, each arm replaced by its own controller's newest command.

An ``ArmCommand`` with no points means "stop and hold where you are" (ROS 1's joint_trajectory_controller
and the industrial drivers; ros2_controllers' controller since Humble refuses an empty trajectory, which is
why the bridge stops an arm with a one-point trajectory at its measured position by default).
"""
import math
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.robot.trajectory import JointTrajectory

# Positions read back from a message may sit a rounding error outside a joint limit.
_LIMIT_TOLERANCE = 1e-6
# An execution slower than asked by less than this is not reported as slowed down.
_SLOWED_TOLERANCE_S = 1e-3


@dataclass(frozen=True)
class ArmCommand:
    """One joint trajectory for one arm's controller. ``positions`` / ``velocities``: one row per point, each
    as long as ``joint_names`` (velocities rows may be empty: not given); ``times_s``: time_from_start."""
    joint_names: tuple
    times_s: tuple = ()
    positions: tuple = ()
    velocities: tuple = ()

    @property
    def is_stop(self):
        return len(self.positions) == 0


def _ceil_ns(seconds):
    return math.ceil(round(seconds * 1e9, 3)) * 1e-9


def arm_points(trajectory, arm_slice):
    """(times_s (K,), positions (K, 7), velocities (K, 7)) of one arm's part of ``trajectory`` (a planned
    robot.trajectory.JointTrajectory over 14 joints), without its start point (where the arm already is).

    Times are rounded up to whole nanoseconds, so the message never asks for more than the velocity limits.
    The trajectory is piecewise linear; a point's velocity is the mean of its two segments' (zero at the end),
    which a controller's spline interpolation passes through smoothly."""
    waypoints = trajectory.waypoints[:, arm_slice]
    times = np.array([_ceil_ns(t) for t in trajectory.times])
    if len(waypoints) < 2:
        return np.zeros(0), np.zeros((0, waypoints.shape[1])), np.zeros((0, waypoints.shape[1]))
    durations = np.diff(times)
    segment_velocities = np.diff(waypoints, axis=0) / np.maximum(durations, 1e-12)[:, None]
    velocities = np.zeros_like(waypoints[1:])
    velocities[:-1] = 0.5 * (segment_velocities[:-1] + segment_velocities[1:])
    return times[1:], waypoints[1:].copy(), velocities


def arm_trajectory(command, arm, joint_names, current, lower, upper, max_velocity):
    """Check ``command`` for ``arm`` (its controller's ``joint_names``, in the robot's order) and time it from
    the arm's ``current`` joints: straight lines between the points, each segment at least as long as the
    points' times ask, longer where the joints' ``max_velocity`` needs it (a too-fast trajectory is slowed
    down, and the reason says so). Returns (JointTrajectory over the arm's joints or None, reason, details):
    refused (None and the reason) when the names are not the arm's joints, a point has the wrong size or a
    NaN, the times do not increase, or a position is outside the joint limits; then nothing may change."""
    expected = list(joint_names)
    names = list(command.joint_names)
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        return None, f"joint_names {names} are not the {arm} arm's joints {expected}", {}
    order = [names.index(name) for name in expected]
    count = len(command.positions)
    if count == 0:
        return None, 'no points (an empty trajectory is a stop, not a motion)', {}
    if len(command.times_s) != count or (command.velocities and len(command.velocities) != count):
        return None, f'{count} points but {len(command.times_s)} times and {len(command.velocities)} velocity rows', {}
    rows = []
    for index, row in enumerate(command.positions):
        if len(row) != len(names):
            return None, f'point {index} has {len(row)} positions for {len(names)} joints', {}
        velocity = command.velocities[index] if command.velocities else ()
        if len(velocity) not in (0, len(names)):
            return None, f'point {index} has {len(velocity)} velocities for {len(names)} joints', {}
        if not (np.all(np.isfinite(row)) and np.all(np.isfinite(velocity))):
            return None, f'point {index} contains NaN or inf', {}
        rows.append(np.asarray(row, float)[order])
    times = np.asarray(command.times_s, float)
    if not np.all(np.isfinite(times)) or times[0] < 0 or np.any(np.diff(times) <= 0):
        return None, f'time_from_start must be finite, >= 0 and strictly increasing, got {times.tolist()}', {}
    positions = np.array(rows)
    outside = (positions < lower - _LIMIT_TOLERANCE) | (positions > upper + _LIMIT_TOLERANCE)
    if np.any(outside):
        point, joint = (int(i) for i in np.argwhere(outside)[0])
        return None, (f'{expected[joint]} at point {point} is {positions[point, joint]:.3f} rad, outside its '
                      f'limits [{lower[joint]:.3f}, {upper[joint]:.3f}]'), {}
    waypoints = np.vstack([np.asarray(current, float), np.clip(positions, lower, upper)])
    requested = np.diff(np.concatenate([[0.0], times]))
    trajectory = JointTrajectory(waypoints, max_velocity, 1.0, min_segment_durations=requested)
    details = {'duration_s': trajectory.duration, 'requested_duration_s': float(times[-1]), 'points': count}
    reason = ''
    if trajectory.duration > times[-1] + _SLOWED_TOLERANCE_S:
        reason = (f'slowed down to the joint velocity limits: {trajectory.duration:.3f} s instead of '
                  f'{times[-1]:.3f} s')
    return trajectory, reason, details


class ArmsTrajectory:
    """Both arms' motion when each follows its own trajectory, started at its own time: the
    JointTrajectory interface (position, velocity, finished, duration, final) over all 14 joints.

    Each part is (trajectory, the joints it takes from it, the joints of the robot it drives, start time);
    time 0 is when the newest part started, so older parts started at negative times."""

    def __init__(self, parts, size):
        self.parts = parts
        self.size = size

    @classmethod
    def replacing(cls, current, now_s, arm_indices, arm_trajectory, size=14):
        """``current`` (a JointTrajectory over the robot or an ArmsTrajectory) at its time ``now_s``, with the
        joints ``arm_indices`` following ``arm_trajectory`` from now on; the other joints carry on."""
        arm_indices = np.asarray(arm_indices)
        if isinstance(current, ArmsTrajectory):
            old = [(t, source, target, start - now_s) for t, source, target, start in current.parts]
        else:
            old = [(current, np.arange(size), np.arange(size), -now_s)]
        parts = []
        for trajectory, source, target, start in old:
            keep = ~np.isin(target, arm_indices)
            if np.any(keep):
                parts.append((trajectory, source[keep], target[keep], start))
        parts.append((arm_trajectory, np.arange(len(arm_indices)), arm_indices, 0.0))
        return cls(parts, size)

    def _sample(self, t, what):
        values = np.zeros(self.size)
        for trajectory, source, target, start in self.parts:
            values[target] = getattr(trajectory, what)(t - start)[source]
        return values

    def position(self, t):
        return self._sample(t, 'position')

    def velocity(self, t):
        return self._sample(t, 'velocity')

    @property
    def duration(self):
        return max(0.0, max(start + trajectory.duration for trajectory, _, _, start in self.parts))

    @property
    def final(self):
        values = np.zeros(self.size)
        for trajectory, source, target, _ in self.parts:
            values[target] = trajectory.final[source]
        return values

    def finished(self, t):
        return t >= self.duration
