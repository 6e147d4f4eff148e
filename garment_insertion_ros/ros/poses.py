"""geometry_msgs/PoseArray <-> (N, 3) gripper positions (the bimanual target and the end-effector poses), and
a Pose as a 4x4 transform (the camera's pose)."""
import numpy as np
from geometry_msgs.msg import Pose, PoseArray, PoseStamped

from garment_insertion_ros.ros.header import make_header, to_time_msg
from garment_insertion_ros.sim.geometry import matrix_to_quat, quat_to_matrix


def pose_array_positions(msg, count=2):
    """(count, 3) positions of a PoseArray; ValueError when it has another length or NaN/inf."""
    if len(msg.poses) != count:
        raise ValueError(f'expected a PoseArray of {count} poses [left, right], got {len(msg.poses)}')
    points = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    if not np.isfinite(points).all():
        raise ValueError('PoseArray holds NaN/inf positions')
    return points


def positions_to_pose_array(positions, frame_id='base', stamp=None):
    """A PoseArray with identity orientations at ``positions`` (N, 3); ``stamp`` as ``header.to_time_msg`` takes it."""
    msg = PoseArray()
    msg.header = make_header(frame_id, stamp)
    for x, y, z in np.asarray(positions, float).reshape(-1, 3):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def target_pose_array(frame_id, stamp_ns, positions, orientations=None):
    """A PoseArray at ``positions`` (N, 3) stamped ``stamp_ns``, each pose keeping the matching
    geometry_msgs/Quaternion of ``orientations`` (the grippers' own: the task is positional; default
    identity)."""
    msg = positions_to_pose_array(positions, frame_id, to_time_msg(int(stamp_ns)))
    for pose, orientation in zip(msg.poses, orientations or ()):
        if orientation is not None:
            pose.orientation = orientation
    return msg


def pose_msg(position, quaternion=(0.0, 0.0, 0.0, 1.0)):
    """A geometry_msgs/Pose at ``position`` (3,) with orientation ``quaternion`` (x, y, z, w)."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (float(v) for v in quaternion)
    return pose


def pose_position(pose):
    return np.array([pose.position.x, pose.position.y, pose.position.z], float)


def pose_orientation(pose):
    return np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w], float)


def pose_to_matrix(pose):
    """4x4 transform of a geometry_msgs/Pose; ValueError for NaN/inf or a zero quaternion."""
    q = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w])
    t = np.array([pose.position.x, pose.position.y, pose.position.z])
    norm = np.linalg.norm(q)
    if not (np.isfinite(q).all() and np.isfinite(t).all()) or norm < 1e-9:
        raise ValueError(f'pose must be finite with a non-zero quaternion, got position {t.tolist()} '
                         f'orientation {q.tolist()}')
    matrix = np.eye(4)
    matrix[:3, :3] = quat_to_matrix(q / norm)
    matrix[:3, 3] = t
    return matrix


def matrix_to_pose_stamped(matrix, frame_id, stamp=None):
    """A geometry_msgs/PoseStamped of a 4x4 transform (the inverse of ``pose_to_matrix``); ``stamp`` as
    ``header.to_time_msg`` takes it."""
    matrix = np.asarray(matrix, float)
    return PoseStamped(header=make_header(frame_id, stamp),
                       pose=pose_msg(matrix[:3, 3], matrix_to_quat(matrix[:3, :3])))
