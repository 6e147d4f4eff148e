"""Bimanual motion planning: end-effector targets -> one synchronised joint trajectory, or a refusal.

Both tool points move along straight lines in Cartesian space, together (one atomic bimanual command,
so the garment held between the grippers is never stretched by one arm arriving first). The lines are
cut into waypoints about ``cartesian_step_m`` (and 0.1 rad of tool rotation) apart; each waypoint is solved by IK seeded from the
previous one and checked by FK. The joints are timed within ``speed_scale`` x their velocity limits and
the tool points within ``max_tool_speed_mps`` (the paper's quasi-static low speeds). The command is refused as a whole, and the robot does not move, when any
waypoint is unreachable or the IK would jump more than ``max_joint_step_rad`` between neighbouring
waypoints (a singularity or a change of arm configuration: that would swing the arm through space).
"""
import math
import time
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.robot.kinematics import quaternion_angle
from garment_insertion_ros.robot.trajectory import JointTrajectory
from garment_insertion_ros.robot.urdf_builder import ARMS

# Orientation changes are cut into waypoints too, so a wrist turn never becomes one joint jump.
ANGULAR_STEP_RAD = 0.1


@dataclass
class ToolTarget:
    """Where one arm's tool point should go, in metres in the base frame; orientation None = free."""
    position: np.ndarray
    orientation: np.ndarray = None


@dataclass
class MotionPlan:
    accepted: bool
    trajectory: JointTrajectory = None
    reason: str = ''
    ik_seconds: float = 0.0
    waypoint_count: int = 0
    details: dict = field(default_factory=dict)


def slerp(q_from, q_to, fraction):
    """Spherical interpolation of unit quaternions (x, y, z, w), taking the short way round."""
    q_from, q_to = np.asarray(q_from, float), np.asarray(q_to, float)
    dot = float(np.dot(q_from, q_to))
    if dot < 0.0:
        q_to, dot = -q_to, -dot
    if dot > 0.9995:
        blended = q_from + fraction * (q_to - q_from)
        return blended / np.linalg.norm(blended)
    angle = math.acos(dot)
    return (math.sin((1 - fraction) * angle) * q_from + math.sin(fraction * angle) * q_to) / math.sin(angle)


class BimanualMotionPlanner:
    def __init__(self, kinematics, cartesian_step_m=0.01, max_joint_step_rad=0.35, speed_scale=0.3,
                 max_travel_m=0.5, max_tool_speed_mps=0.1):
        self.kinematics = kinematics
        self.cartesian_step_m = float(cartesian_step_m)
        self.max_joint_step_rad = float(max_joint_step_rad)
        self.speed_scale = float(speed_scale)
        self.max_travel_m = float(max_travel_m)
        self.max_tool_speed_mps = float(max_tool_speed_mps)

    def plan(self, current_joints, targets):
        """``targets``: {'left': ToolTarget, 'right': ToolTarget}. Returns a MotionPlan."""
        started = time.perf_counter()
        current_joints = np.asarray(current_joints, float).reshape(14)
        starts = dict(zip(ARMS, self.kinematics.tool_poses(current_joints)))
        travel = {arm: float(np.linalg.norm(targets[arm].position - starts[arm][0])) for arm in ARMS}
        for arm in ARMS:
            if travel[arm] > self.max_travel_m:
                return MotionPlan(False, reason=f'{arm} target is {travel[arm]:.3f} m away from the current tool '
                                                f'point, more than max_travel_m = {self.max_travel_m:.3f} m')
        turn = {arm: 0.0 if targets[arm].orientation is None
                else quaternion_angle(starts[arm][1], targets[arm].orientation / np.linalg.norm(targets[arm].orientation))
                for arm in ARMS}
        count = max(1, int(math.ceil(max(travel.values()) / self.cartesian_step_m)),
                    int(math.ceil(max(turn.values()) / ANGULAR_STEP_RAD)))
        waypoints = [current_joints]
        seed = current_joints
        for index in range(1, count + 1):
            fraction = index / count
            joints = seed.copy()
            for arm in ARMS:
                start_position, start_orientation = starts[arm]
                target = targets[arm]
                position = start_position + fraction * (target.position - start_position)
                orientation = None
                if target.orientation is not None:
                    orientation = slerp(start_orientation, target.orientation / np.linalg.norm(target.orientation),
                                        fraction)
                result = self.kinematics.solve(arm, position, orientation, seed=seed)
                if not result.reachable:
                    where = 'the target' if index == count else f'waypoint {index}/{count} on the way'
                    return MotionPlan(False, reason=f'unreachable ({where}): {result.reason}',
                                      ik_seconds=time.perf_counter() - started, waypoint_count=count)
                joints[self.kinematics.arm_slice(arm)] = result.joints
            jump = float(np.max(np.abs(joints - seed)))
            if jump > self.max_joint_step_rad:
                return MotionPlan(False, reason=f'IK would jump {jump:.2f} rad between waypoints {index - 1} and '
                                                f'{index} of {count} (max_joint_step_rad {self.max_joint_step_rad:.2f}):'
                                                f' near a singularity or joint limit',
                                  ik_seconds=time.perf_counter() - started, waypoint_count=count)
            waypoints.append(joints)
            seed = joints
        # Quasi-static dressing: the tool points, not only the joints, are speed-limited.
        segment_length = max(travel.values()) / count
        trajectory = JointTrajectory(waypoints, self.kinematics.limits.velocity, self.speed_scale,
                                     min_segment_durations=np.full(count, segment_length / self.max_tool_speed_mps))
        return MotionPlan(True, trajectory=trajectory, ik_seconds=time.perf_counter() - started,
                          waypoint_count=count, details={'travel_m': travel})
