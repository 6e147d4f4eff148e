"""Body tracking over DDS: the fake robot's head steps back (body_motion), perception_node follows it on its
live camera and publishes the moved cloud, its pose and velocity; a registration out of bounds publishes no
cloud (fail closed) until it is within bounds again."""
import json

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.ros.poses import pose_to_matrix
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, start_node


def _set(node, name, value):
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    assert call_service(node, SetParameters, '/perception_node/set_parameters', request).results[0].successful


def test_a_moving_head_is_tracked_and_a_failed_registration_publishes_no_cloud(processes, ros_node):
    start_node(processes, 'fake_robot_node', {'scene': 'gown_head', 'body_motion': 'step_back',
                                              'body_motion_speed': 0.1})
    perception = start_node(processes, 'perception_node')
    node = ros_node('body_tracking_check')
    body = Collector(node, PointCloud2, '/perception/body_points', latched_qos())
    pose = Collector(node, PoseStamped, '/perception/body_pose', sensor_data_qos())
    velocity = Collector(node, TwistStamped, '/perception/body_velocity', sensor_data_qos())
    status = Collector(node, String, '/perception_node/body_tracking_status', 10)
    truth = Collector(node, PointCloud2, '/sim/body_points', sensor_data_qos())

    def truth_shift():
        messages = truth.matching(lambda m: True)
        if len(messages) < 2:
            return 0.0
        return float(np.linalg.norm(pointcloud2_to_xyz(messages[-1]).mean(0) - pointcloud2_to_xyz(messages[0]).mean(0)))
    # step_back: 0.1 m from 3 s of robot time on, then it stands
    wait_until(lambda: truth_shift() > 0.095 and body.count() > 5, 150,
               message=f'the head stepping back and tracked (log so far:\n{perception.output})')
    wait_until(lambda: body.count() > 5 + 5, 60, message='tracked frames after the step')

    truths = {time_msg_to_ns(m.header.stamp): pointcloud2_to_xyz(m) for m in truth.matching(lambda m: True)}
    # Poses are relative to the frame perception captured the body in, which on a loaded machine can come
    # after the step began: judge each pose's motion since the first pose that has a ground-truth frame.
    tracked = [(time_msg_to_ns(m.header.stamp), m) for m in pose.matching(lambda m: True)]
    tracked = [(stamp, m) for stamp, m in tracked if stamp in truths]
    assert tracked, 'tracked poses stamped like ground-truth frames'
    base_stamp, base_msg = tracked[0]
    rest, base_inverse = truths[base_stamp], np.linalg.inv(pose_to_matrix(base_msg.pose))
    top = rest[:, 2] > rest[:, 2].max() - 0.05        # the skull's cap: what the camera above sees of it
    surface_errors, cloud_errors = [], []
    for stamp, msg in tracked[1:]:
        assert msg.header.frame_id == 'base'
        displacement = pose_to_matrix(msg.pose) @ base_inverse
        error = np.linalg.norm(rest @ displacement[:3, :3].T + displacement[:3, 3] - truths[stamp], axis=1)
        surface_errors.append(error[top].max())
        cloud_errors.append(error.max())
    assert len(surface_errors) >= 5, 'tracked poses stamped like ground-truth frames'
    print(f'tracked head cap: median {1e3 * np.median(surface_errors):.1f} mm, max {1e3 * np.max(surface_errors):.1f} '
          f'mm; whole head and neck: median {1e3 * np.median(cloud_errors):.1f} mm, max '
          f'{1e3 * np.max(cloud_errors):.1f} mm over {len(surface_errors)} frames')
    assert np.median(surface_errors) < 0.006 and np.max(surface_errors) < 0.02
    # the unseen neck follows the least certain part, the rotation (BodyTrack.weak_rotations)
    assert np.max(cloud_errors) < 0.08
    # the published clouds are one captured cloud moved by the published poses of the same frames
    clouds = {time_msg_to_ns(m.header.stamp): pointcloud2_to_xyz(m) for m in body.matching(lambda m: True)}
    poses = {time_msg_to_ns(m.header.stamp): pose_to_matrix(m.pose) for m in pose.matching(lambda m: True)}
    both = sorted(set(clouds) & set(poses))
    assert len(both) >= 2
    first, last = both[0], both[-1]
    relative = poses[last] @ np.linalg.inv(poses[first])
    np.testing.assert_allclose(clouds[first] @ relative[:3, :3].T + relative[:3, 3], clouds[last], atol=1e-4)
    # the velocity saw the step as fast as the ground truth did (the fake robot's time may run slower than
    # the stamps' wall clock under load, so the truth's speed is measured the same way, over 3 frames)
    speeds = [np.linalg.norm([m.twist.linear.x, m.twist.linear.y, m.twist.linear.z])
              for m in velocity.matching(lambda m: True)]
    stamps = sorted(truths)
    true_speeds = [np.linalg.norm(truths[b].mean(0) - truths[a].mean(0)) / ((b - a) * 1e-9)
                   for a, b in zip(stamps, stamps[3:])]
    assert 0.5 * max(true_speeds) < max(speeds) < 2.0 * max(true_speeds) + 0.01, \
        f'peak tracked speed {max(speeds):.3f} m/s, ground truth {max(true_speeds):.3f} m/s'
    last_status = json.loads(status.last().data)
    assert last_status['ok'] and 'weak_rotations' in last_status

    # fail closed: with an unreachable RMSE bound no cloud is published, and it resumes once reachable
    _set(node, 'body_tracking_max_rmse', 0.0001)
    wait_until(lambda: status.matching(lambda m: json.loads(m.data)['status'] == 'high_rmse'), 30,
               message='a frame refused for its inlier RMSE')
    refused_at = status.count()
    published = body.count()
    wait_until(lambda: status.count() >= refused_at + 5, 30, message='more refused frames')
    refused = [json.loads(m.data) for m in status.messages[refused_at:]]
    assert all(not r['ok'] for r in refused), refused
    assert body.count() == published, 'a refused frame must publish no body cloud'
    _set(node, 'body_tracking_max_rmse', 0.006)
    wait_until(lambda: body.count() > published, 30, message='tracking again within bounds')
