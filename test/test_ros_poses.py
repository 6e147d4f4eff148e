"""geometry_msgs poses <-> numpy (ros/poses.py): the targets the planner publishes, the camera's pose."""
import numpy as np
import pytest
from geometry_msgs.msg import Pose, Quaternion

from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.poses import (matrix_to_pose_stamped, pose_array_positions, pose_to_matrix,
                                             target_pose_array)


def test_a_target_pose_array_keeps_the_stamp_and_the_grippers_orientations():
    turned = Quaternion(x=0.0, y=1.0, z=0.0, w=0.0)
    msg = target_pose_array('base', 1_700_000_000_123_456_789, [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], [turned, None])
    assert msg.header.frame_id == 'base' and time_msg_to_ns(msg.header.stamp) == 1_700_000_000_123_456_789
    assert np.allclose(pose_array_positions(msg), [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    assert msg.poses[0].orientation == turned and msg.poses[1].orientation.w == 1.0


def test_a_pose_as_a_transform_and_a_bad_pose_refused():
    pose = Pose()
    pose.position.x, pose.orientation.z, pose.orientation.w = 0.5, 2.0, 0.0   # unnormalised: 180 deg about z
    matrix = pose_to_matrix(pose)
    assert np.allclose(matrix[:3, :3], np.diag([-1.0, -1.0, 1.0])) and np.allclose(matrix[:3, 3], [0.5, 0, 0])
    pose.orientation.z = 0.0
    with pytest.raises(ValueError, match='non-zero quaternion'):
        pose_to_matrix(pose)


def test_a_transform_becomes_a_stamped_pose_and_back():
    from garment_insertion_ros.sim.geometry import quat_from_axis_angle, quat_to_matrix
    matrix = np.eye(4)
    matrix[:3, :3] = quat_to_matrix(quat_from_axis_angle((1.0, -2.0, 0.5), 2.7))
    matrix[:3, 3] = (0.3, -1.2, 0.8)
    msg = matrix_to_pose_stamped(matrix, 'base', 7 * 10 ** 9 + 5)
    assert msg.header.frame_id == 'base' and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 5)
    np.testing.assert_allclose(pose_to_matrix(msg.pose), matrix, atol=1e-12)
