"""perception_node on the fake robot's live camera: the extracted opening against the simulator's ground
truth, the latched body cloud, frames and timing."""
import json

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32, String

from garment_insertion_ros.nodes.perception_node import pose_to_matrix
from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, start_node


def _nearest_mean_mm(points, reference):
    distances = np.linalg.norm(points[:, None, :] - reference[None], axis=-1).min(axis=1)
    return 1000 * float(distances.mean())


def test_opening_and_body_from_the_live_camera_match_the_ground_truth(processes, ros_node):
    start_node(processes, 'fake_robot_node', {'scene': 'scarf_head'})
    perception = start_node(processes, 'perception_node')
    node = ros_node('perception_check')
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    body = Collector(node, PointCloud2, '/perception/body_points', latched_qos())
    truth = Collector(node, PointCloud2, '/sim/opening_points', sensor_data_qos())
    truth_body = Collector(node, PointCloud2, '/sim/body_points', sensor_data_qos())
    camera_pose = Collector(node, PoseStamped, '/camera/pose', latched_qos())
    timing = Collector(node, Float32, '/perception/processing_ms', 10)
    status = Collector(node, String, '/perception/status', 10)
    wait_until(lambda: opening.count() >= 5 and body.count() and truth_body.count(), 90,
               message=f'perception output (log so far:\n{perception.output})')

    # Match each perceived opening with the ground truth of the same camera frame (same stamp).
    truths = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in truth.matching(lambda m: True)}
    errors = []
    for msg in opening.matching(lambda m: True):
        reference = truths.get((msg.header.stamp.sec, msg.header.stamp.nanosec))
        if reference is not None:
            assert msg.header.frame_id == 'base'
            errors.append(_nearest_mean_mm(pointcloud2_to_xyz(msg), pointcloud2_to_xyz(reference)))
    assert errors, 'no perceived opening had a ground-truth frame with the same stamp'
    print(f'opening error vs ground truth: median {np.median(errors):.1f} mm over {len(errors)} frames')
    assert np.median(errors) < 15.0, f'mean opening-point error {errors} mm'  # scarf radius is 85 mm
    perceived_body = pointcloud2_to_xyz(body.last())
    centre_error = np.linalg.norm(perceived_body.mean(0) - pointcloud2_to_xyz(truth_body.last()).mean(0))
    assert centre_error < 0.08, f'body centroid {centre_error:.3f} m from the ground truth'
    assert 0 < np.median([m.data for m in timing.matching(lambda m: True)]) < 1000
    assert json.loads(status.last().data)['published'] >= 5

    # output_frame camera: the same cloud in the camera's optical frame (base_T_camera from /camera/pose)
    request = SetParameters.Request(parameters=[Parameter('output_frame', value='camera').to_parameter_msg()])
    assert call_service(node, SetParameters, '/perception_node/set_parameters', request).results[0].successful
    in_camera = wait_until(lambda: opening.matching(lambda m: m.header.frame_id == 'camera_color_optical_frame'),
                           30, message='an opening in the camera frame')[0]
    stamp = (in_camera.header.stamp.sec, in_camera.header.stamp.nanosec)
    reference = wait_until(lambda: truth.matching(lambda m: (m.header.stamp.sec, m.header.stamp.nanosec) == stamp),
                           10, message='the ground truth of that frame')[0]
    in_base = transform_points(pointcloud2_to_xyz(in_camera), pose_to_matrix(camera_pose.last().pose))
    assert _nearest_mean_mm(in_base, pointcloud2_to_xyz(reference)) < 15.0
