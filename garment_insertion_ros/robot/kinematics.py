"""Forward and inverse kinematics of the Baxter-like robot in its own PyBullet DIRECT client.

The arms live in this separate, purely kinematic client: they never take part in the cloth simulation
(no collisions with the garment or the body); the simulated grippers only follow the end-effector points.

Positions are metres and orientations (x, y, z, w) quaternions, both in the robot ``base`` frame.
IK is PyBullet's damped least squares with null-space joint limits, seeded from the current joints, then
clamped to the joint limits and verified by forward kinematics: a solution whose tool point misses the
target by more than the tolerance is refused as unreachable rather than returned approximately.
"""
import time
from dataclasses import dataclass, field

import numpy as np
import pybullet

from garment_insertion_ros.robot.urdf_builder import ARMS, URDF_FILE, joint_names, tool_link

DEFAULT_POSITION_TOLERANCE_M = 0.002
DEFAULT_ORIENTATION_TOLERANCE_RAD = 0.05
# Elbows bent, grippers ~0.7 m in front of the base and 0.2 m above it, pointing down (left arm; the
# right arm mirrors it). The start seed of the IK at reset.
NOMINAL_ARM_POSTURE = (-0.8, -1.1, -0.1, 1.47, 0.05, 1.22, -0.13)


@dataclass(frozen=True)
class IKResult:
    """Outcome of one arm's IK: ``joints`` (7,) when reachable, else None and ``reason`` says why."""
    reachable: bool
    joints: np.ndarray = None
    position_error_m: float = float('inf')
    orientation_error_rad: float = 0.0
    reason: str = ''
    seconds: float = 0.0


@dataclass
class JointLimits:
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    names: list = field(default_factory=list)

    def clamp(self, joints):
        return np.clip(joints, self.lower, self.upper)

    def contains(self, joints, tolerance=1e-9):
        return bool(np.all(joints >= self.lower - tolerance) and np.all(joints <= self.upper + tolerance))


def quaternion_angle(q_a, q_b):
    """Rotation angle (rad) between two unit quaternions (x, y, z, w)."""
    dot = abs(float(np.dot(np.asarray(q_a, float), np.asarray(q_b, float))))
    return 2.0 * float(np.arccos(min(1.0, dot)))


class BimanualKinematics:
    """Both arms of the URDF in one DIRECT client. Joint vectors are (7,) per arm or (14,) [left, right]."""

    def __init__(self, urdf_path=URDF_FILE, position_tolerance_m=DEFAULT_POSITION_TOLERANCE_M,
                 orientation_tolerance_rad=DEFAULT_ORIENTATION_TOLERANCE_RAD, max_iterations=200):
        self.position_tolerance_m = float(position_tolerance_m)
        self.orientation_tolerance_rad = float(orientation_tolerance_rad)
        self.max_iterations = int(max_iterations)
        self._client = pybullet.connect(pybullet.DIRECT)
        self._body = pybullet.loadURDF(urdf_path, useFixedBase=True, physicsClientId=self._client)
        self._index_by_joint = {}
        self._index_by_link = {}
        self._movable = []  # joint indices in PyBullet's DoF order (the order IK returns)
        lower, upper, velocity = [], [], []
        for index in range(pybullet.getNumJoints(self._body, physicsClientId=self._client)):
            info = pybullet.getJointInfo(self._body, index, physicsClientId=self._client)
            name, kind, link = info[1].decode(), info[2], info[12].decode()
            self._index_by_joint[name] = index
            self._index_by_link[link] = index
            if kind != pybullet.JOINT_FIXED:
                self._movable.append(index)
                lower.append(info[8])
                upper.append(info[9])
                velocity.append(info[11])
        self._dof_of_joint = {index: dof for dof, index in enumerate(self._movable)}
        self.joint_names = [name for arm in ARMS for name in joint_names(arm)]
        order = [self._dof_of_joint[self._index_by_joint[name]] for name in self.joint_names]
        self._order = np.array(order)  # maps [left7, right7] -> PyBullet DoF positions
        self.limits = JointLimits(np.array(lower)[self._order], np.array(upper)[self._order],
                                  np.array(velocity)[self._order], list(self.joint_names))
        self._tool_index = {arm: self._index_by_link[tool_link(arm)] for arm in ARMS}
        self._joints = np.zeros(14)
        self.set_joints(self.nominal_joints())

    # ---- state -------------------------------------------------------------------------------------
    @staticmethod
    def arm_slice(arm):
        return slice(0, 7) if arm == 'left' else slice(7, 14)

    def nominal_joints(self):
        """(14,) a comfortable posture: the right arm mirrors the left (s0, e0, w0, w2 change sign)."""
        left = np.array(NOMINAL_ARM_POSTURE)
        right = left * np.array([-1, 1, -1, 1, -1, 1, -1])
        return np.concatenate([left, right])

    def set_joints(self, joints):
        joints = np.asarray(joints, float).reshape(14)
        for name, value in zip(self.joint_names, joints):
            pybullet.resetJointState(self._body, self._index_by_joint[name], float(value),
                                     physicsClientId=self._client)
        self._joints = joints.copy()

    @property
    def joints(self):
        return self._joints.copy()

    # ---- forward kinematics ------------------------------------------------------------------------
    def tool_pose(self, arm, joints=None):
        """(position (3,), quaternion (4,) xyzw) of the arm's gripper tool point at ``joints`` (14,)."""
        if joints is not None:
            saved = self._joints
            self.set_joints(joints)
        state = pybullet.getLinkState(self._body, self._tool_index[arm], computeForwardKinematics=True,
                                      physicsClientId=self._client)
        pose = np.array(state[4]), np.array(state[5])
        if joints is not None:
            self.set_joints(saved)
        return pose

    def tool_poses(self, joints=None):
        """[(position, quaternion) left, (position, quaternion) right]."""
        if joints is not None:
            saved = self._joints
            self.set_joints(joints)
        poses = [self.tool_pose(arm) for arm in ARMS]
        if joints is not None:
            self.set_joints(saved)
        return poses

    # ---- inverse kinematics ------------------------------------------------------------------------
    def solve(self, arm, position, orientation=None, seed=None):
        """IK for one arm; ``seed`` (14,) defaults to the current joints and is also the null-space rest pose.

        Returns an IKResult; the solution is within the joint limits and its FK reaches ``position``
        within ``position_tolerance_m`` (and ``orientation`` within ``orientation_tolerance_rad`` if given).
        """
        started = time.perf_counter()
        position = np.asarray(position, float).reshape(3)
        seed = self._joints if seed is None else np.asarray(seed, float).reshape(14)
        if not np.all(np.isfinite(position)):
            return IKResult(False, reason='target position is not finite')
        if orientation is not None:
            orientation = np.asarray(orientation, float).reshape(4)
            norm = float(np.linalg.norm(orientation))
            if not np.isfinite(norm) or norm < 1e-6:
                return IKResult(False, reason='target orientation is not a valid quaternion')
            orientation = orientation / norm
        arm_part = self.arm_slice(arm)
        candidate = seed.copy()
        best = None
        # PyBullet stops at maxNumIterations or the residual; restarting from its own answer (and resting
        # the null space there) converges where one call stalls, e.g. next to a joint limit.
        for _ in range(4):
            dof = np.empty(14)
            dof[self._order] = candidate
            ranges = self.limits.upper - self.limits.lower
            solution = pybullet.calculateInverseKinematics(
                self._body, self._tool_index[arm], position.tolist(),
                targetOrientation=None if orientation is None else orientation.tolist(),
                lowerLimits=self._to_dof(self.limits.lower), upperLimits=self._to_dof(self.limits.upper),
                jointRanges=self._to_dof(ranges), restPoses=self._to_dof(candidate),
                currentPositions=dof.tolist(), maxNumIterations=self.max_iterations,
                residualThreshold=self.position_tolerance_m * 0.05, physicsClientId=self._client)
            solved = np.asarray(solution)[self._order]
            candidate = seed.copy()
            candidate[arm_part] = self.limits.clamp(solved)[arm_part]
            reached, rotation = self.tool_pose(arm, candidate)
            error = float(np.linalg.norm(reached - position))
            angle = 0.0 if orientation is None else quaternion_angle(rotation, orientation)
            if best is None or error + angle * 0.1 < best[1] + best[2] * 0.1:
                best = (candidate.copy(), error, angle)
            if error <= self.position_tolerance_m and angle <= self.orientation_tolerance_rad:
                break
        joints, error, angle = best
        seconds = time.perf_counter() - started
        if error > self.position_tolerance_m:
            return IKResult(False, position_error_m=error, orientation_error_rad=angle, seconds=seconds,
                            reason=f'{arm} arm cannot reach ({position[0]:.3f}, {position[1]:.3f}, '
                                   f'{position[2]:.3f}) m: best IK misses by {error * 1000:.1f} mm '
                                   f'(tolerance {self.position_tolerance_m * 1000:.1f} mm)')
        if angle > self.orientation_tolerance_rad:
            return IKResult(False, position_error_m=error, orientation_error_rad=angle, seconds=seconds,
                            reason=f'{arm} arm cannot reach the target orientation: off by '
                                   f'{np.degrees(angle):.1f} deg')
        return IKResult(True, joints=joints[arm_part].copy(), position_error_m=error,
                        orientation_error_rad=angle, seconds=seconds)

    def _to_dof(self, values14):
        dof = np.empty(14)
        dof[self._order] = values14
        return dof.tolist()

    def close(self):
        if self._client is not None:
            try:
                pybullet.disconnect(physicsClientId=self._client)
            except pybullet.error:
                pass
            self._client = None
