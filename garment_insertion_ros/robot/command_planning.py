"""Cartesian tool targets -> a checked, velocity-limited joint trajectory, or a refusal with its reason.

One implementation for every robot front end: the fake robot (robot/fake_robot.py) plans with it, and so
does the bridge to a real arm's controllers (robot/arm_bridge.py), so both accept and refuse the same targets
with the same words. The checks, in order:

- the message itself (``message_refusal``): in the robot base frame (there is no tf2), two poses [left, right];
- the target (``CommandPlanner.plan``): two positions, finite; with ``track_orientation`` valid quaternions;
- the motion (robot/motion.py): within ``max_travel_m`` of the current tool points, every waypoint of the
  straight tool paths reachable (IK checked by FK), no IK jump past ``max_joint_step_rad``; timed within
  ``speed_scale`` x the joint velocity limits and ``max_tool_speed_mps``.

A per-arm command gives None for the other arm, which keeps its current goal (the end of its current motion).
The stop rules (e-stop, target age, dead-man) are robot/stop.py's.
"""
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.robot.motion import BimanualMotionPlanner, ToolTarget
from garment_insertion_ros.robot.urdf_builder import ARMS


@dataclass
class MotionConfig:
    """The planning limits, shared by the fake robot (FakeRobotConfig extends it) and the arm bridge."""
    speed_scale: float = 0.3             # fraction of the joint velocity limits
    max_tool_speed_mps: float = 0.1
    cartesian_step_m: float = 0.01
    max_joint_step_rad: float = 0.35
    max_travel_m: float = 0.5
    ik_position_tolerance_m: float = 0.002
    ik_orientation_tolerance_rad: float = 0.05
    track_orientation: bool = False      # False: the targets' orientations are ignored (position-only IK)


@dataclass
class Outcome:
    accepted: bool
    reason: str = ''
    details: dict = field(default_factory=dict)


@dataclass
class PlannedCommand:
    outcome: Outcome
    trajectory: object = None   # robot.trajectory.JointTrajectory (14 joints) when accepted


def message_refusal(frame_id, base_frame, topic, pose_count=None):
    """Why a target message on ``topic`` cannot even be read, or None: its frame (no tf2, so targets must be
    in the robot base frame) and, for a [left, right] PoseArray, its length."""
    if frame_id != base_frame:
        return f"{topic} is in frame '{frame_id}', expected '{base_frame}' (no tf2: targets must be given in " \
               f'the robot base frame)'
    if pose_count is not None and pose_count != 2:
        return f'{topic} holds {pose_count} poses, expected 2 [left, right]'
    return None


def command_report(outcome, source, stamp_ns=None):
    """The JSON-ready /robot/command_status report of one planned command (the planner matches its own
    targets by ``stamp_ns``, the target's header stamp)."""
    report = {'accepted': outcome.accepted, 'reason': outcome.reason, 'source': source}
    if stamp_ns is not None:
        report['stamp_ns'] = stamp_ns
    if 'ik_seconds' in outcome.details:
        report['ik_ms'] = round(outcome.details['ik_seconds'] * 1000, 2)
    if 'duration_s' in outcome.details:
        report['duration_s'] = round(outcome.details['duration_s'], 3)
    return report


class CommandPlanner:
    """Validation and planning of one [left, right] tool target, on the robot's kinematics."""

    def __init__(self, kinematics, motion_planner, track_orientation=False):
        self.kinematics = kinematics
        self.motion_planner = motion_planner
        self.track_orientation = bool(track_orientation)

    @classmethod
    def from_config(cls, kinematics, config):
        """From a MotionConfig (FakeRobotConfig is one)."""
        motion_planner = BimanualMotionPlanner(
            kinematics, cartesian_step_m=config.cartesian_step_m, max_joint_step_rad=config.max_joint_step_rad,
            speed_scale=config.speed_scale, max_travel_m=config.max_travel_m,
            max_tool_speed_mps=config.max_tool_speed_mps)
        return cls(kinematics, motion_planner, config.track_orientation)

    def _complete_with_goals(self, goal_joints, positions, orientations):
        goals = self.kinematics.tool_poses(goal_joints)
        positions = [goals[i][0] if p is None else p for i, p in enumerate(positions)]
        if orientations is not None:
            orientations = [goals[i][1] if q is None else q for i, q in enumerate(orientations)]
        return positions, orientations

    def plan(self, current_joints, goal_joints, positions, orientations=None):
        """Plan from ``current_joints`` (14,) to tool ``positions`` [left, right] (metres, base frame; None
        keeps that arm's goal, the tool pose at ``goal_joints``). Returns a PlannedCommand."""
        if len(positions) != 2 or (orientations is not None and len(orientations) != 2):
            return PlannedCommand(Outcome(False, f'expected 2 poses [left, right], got {len(positions)}'))
        positions, orientations = self._complete_with_goals(goal_joints, positions, orientations)
        positions = np.asarray(positions, float)
        if positions.shape != (2, 3):
            return PlannedCommand(Outcome(False, f'expected 2 positions [left, right], got shape {positions.shape}'))
        if not np.all(np.isfinite(positions)):
            return PlannedCommand(Outcome(False, 'target position contains NaN or inf'))
        use_orientation = self.track_orientation and orientations is not None
        if use_orientation:
            orientations = np.asarray(orientations, float)
            norms = np.linalg.norm(orientations, axis=1) if orientations.shape == (2, 4) else None
            if norms is None or not np.all(np.isfinite(norms)) or np.any(norms < 1e-6):
                return PlannedCommand(Outcome(False, 'target orientation is not a valid unit quaternion (x, y, z, w)'))
        targets = {arm: ToolTarget(positions[index], orientations[index] if use_orientation else None)
                   for index, arm in enumerate(ARMS)}
        plan = self.motion_planner.plan(current_joints, targets)
        if not plan.accepted:
            return PlannedCommand(Outcome(False, plan.reason, {'ik_seconds': plan.ik_seconds}))
        return PlannedCommand(Outcome(True, details={'ik_seconds': plan.ik_seconds,
                                                     'duration_s': plan.trajectory.duration,
                                                     'waypoints': plan.waypoint_count}), plan.trajectory)
