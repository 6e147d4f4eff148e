"""geometry_msgs/PoseArray <-> (N, 3) gripper positions (the bimanual target and the end-effector poses)."""
import numpy as np
from geometry_msgs.msg import Pose, PoseArray


def pose_array_positions(msg, count=2):
    """(count, 3) positions of a PoseArray; ValueError when it has another length or NaN/inf."""
    if len(msg.poses) != count:
        raise ValueError(f'expected a PoseArray of {count} poses [left, right], got {len(msg.poses)}')
    points = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    if not np.isfinite(points).all():
        raise ValueError('PoseArray holds NaN/inf positions')
    return points


def positions_to_pose_array(positions, frame_id='base', stamp=None):
    """A PoseArray with identity orientations at ``positions`` (N, 3)."""
    msg = PoseArray()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    for x, y, z in np.asarray(positions, float).reshape(-1, 3):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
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
