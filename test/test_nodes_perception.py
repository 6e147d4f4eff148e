"""perception_node on the fake robot's live camera: the extracted opening against the simulator's ground
truth, the latched body cloud, frames and timing."""
import json

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32, String

from garment_insertion_ros.ros.paths import package_file
from garment_insertion_ros.ros.poses import pose_to_matrix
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
    timing = Collector(node, Float32, '/perception_node/processing_ms', 10)
    status = Collector(node, String, '/perception_node/status', 10)
    wait_until(lambda: opening.count() >= 5 and body.count() and truth_body.count(), 90,
               message=f'perception output (log so far:\n{perception.output})')

    # Match each perceived opening with the ground truth of the same camera frame (same stamp). The test's
    # subscription to the ground truth may match later than perception's to the camera: wait for a few pairs.
    def matched_errors():
        truths = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in truth.matching(lambda m: True)}
        errors = []
        for msg in opening.matching(lambda m: True):
            reference = truths.get((msg.header.stamp.sec, msg.header.stamp.nanosec))
            if reference is not None:
                assert msg.header.frame_id == 'base'
                errors.append(_nearest_mean_mm(pointcloud2_to_xyz(msg), pointcloud2_to_xyz(reference)))
        return errors if len(errors) >= 3 else None

    errors = wait_until(matched_errors, 60, interval_s=0.5,   # each poll converts every cloud collected so far
                        message='three perceived openings with a ground-truth frame of the same stamp')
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


def test_the_scarf_scenes_side_cameras_reach_perception(processes, ros_node, tmp_path):
    """The fake robot publishes the scene's extra_cameras; perception_node takes the band from each and carves
    the body cloud with their frames, and says which it could not use (here one it has no frames from)."""
    from sensor_msgs.msg import Image
    start_node(processes, 'fake_robot_node', {'scene': 'scarf_head'})
    names = [f'extra_camera_{index}' for index in range(1, 5)]
    config = yaml.safe_load(package_file('config/perception.yaml').read_text())
    config['body']['carve_with_side_cameras'] = True
    (tmp_path / 'perception.yaml').write_text(yaml.safe_dump(config))
    perception = start_node(processes, 'perception_node', {'extra_cameras': names + ['no_such_camera'],
                                                           'perception_config': str(tmp_path / 'perception.yaml')})
    node = ros_node('side_camera_check')
    side = Collector(node, Image, '/extra_camera_1/color/image_raw', sensor_data_qos())
    side_pose = Collector(node, PoseStamped, '/extra_camera_1/pose', latched_qos())
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    status = Collector(node, String, '/perception_node/status', 10)

    def every_side_camera_used():
        return status.matching(lambda m: all(json.loads(m.data).get('extra_cameras', {}).get(name) == 'used'
                                             for name in names))
    last = wait_until(every_side_camera_used, 90, message=f'the side cameras used (log:\n{perception.output})')[-1]
    assert json.loads(last.data)['extra_cameras']['no_such_camera'] == 'no frame yet'
    # the body capture waited for the side cameras' frames, was carved by the four, and went on without the fifth
    views = json.loads(last.data)['body_capture_views']
    assert {name: views.get(name) for name in names} == {name: 'used' for name in names}, last.data
    assert views['no_such_camera'] == 'not used: no frame yet'
    # perception_node may have its frames before this test's own best-effort subscription has one
    wait_until(lambda: side.last() is not None and side_pose.last() is not None, 30,
               message='a side camera frame and pose at the test')
    assert side.last().width == 320 and side.last().header.frame_id == 'extra_camera_1_color_optical_frame'
    assert side_pose.last().header.frame_id == 'base'
    wait_until(lambda: opening.count() >= 3, 30, message='openings with the side cameras')
    assert 'Traceback' not in perception.output


# --- issue #16: any garment colour, the body without an opening, stamped status (real node process) ---------

def _camera_rig(node):
    """Publishers of a camera (identity pose in base, so base = camera frame) and of the grippers."""
    from sensor_msgs.msg import CameraInfo, Image
    from geometry_msgs.msg import PoseArray
    publishers = {
        'colour': node.create_publisher(Image, '/camera/color/image_raw', sensor_data_qos()),
        'depth': node.create_publisher(Image, '/camera/aligned_depth_to_color/image_raw', sensor_data_qos()),
        'info': node.create_publisher(CameraInfo, '/camera/color/camera_info', sensor_data_qos()),
        'pose': node.create_publisher(PoseStamped, '/camera/pose', latched_qos()),
        'grippers': node.create_publisher(PoseArray, '/ee_poses', sensor_data_qos()),
    }
    pose = PoseStamped()
    pose.header.frame_id = 'base'
    pose.pose.orientation.w = 1.0
    publishers['pose'].publish(pose)
    return publishers


def _publish_frame(node, publishers, frame, grippers):
    """One realistic frame (and the grippers' poses just before it); returns its stamp in ns."""
    from garment_insertion_ros.ros.camera_info import Intrinsics as RosIntrinsics, intrinsics_to_camera_info
    from garment_insertion_ros.ros.image import metres_to_depth_image, numpy_to_image
    from garment_insertion_ros.ros.poses import positions_to_pose_array
    stamp = node.get_clock().now().to_msg()
    publishers['grippers'].publish(positions_to_pose_array(grippers, 'base', stamp))
    publishers['info'].publish(intrinsics_to_camera_info(RosIntrinsics.from_any(frame.intrinsics),
                                                         'camera_color_optical_frame', stamp))
    publishers['colour'].publish(numpy_to_image(frame.rgb, 'rgb8', 'camera_color_optical_frame', stamp))
    publishers['depth'].publish(metres_to_depth_image(frame.depth, '16UC1', 'camera_color_optical_frame', stamp))
    return stamp.sec * 10 ** 9 + stamp.nanosec


def test_a_blue_garment_is_learned_by_the_calibrate_service_and_the_body_comes_first(processes, ros_node):
    """Issue #16: with a blue garment and the default (red) colours no body cloud was ever published
    (no_garment_pixels on every frame), the colour was settable only in a perception YAML and statuses had no
    stamp. Now: the body comes with the first frame, every status names its frame's stamp, the colours are
    node parameters (checked ranges) and ~/calibrate_garment learns them from one frame."""
    from rcl_interfaces.srv import GetParameters
    from std_srvs.srv import Trigger
    from garment_insertion_ros.perception.appearance import SKIN_TONES
    from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, Sphere, render

    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.13, 0.13), height=0.03, look='blue')
    grippers = band.curve(2)
    frame = render([band, Sphere((0.0, 0.0, 0.75), 0.09, SKIN_TONES[1], skin=True)]
                   + [Sphere(tuple(p), 0.0075, GRIPPER_RGB) for p in grippers], level='realistic', seed=4)
    perception = start_node(processes, 'perception_node')
    node = ros_node('blue_garment_camera')
    publishers = _camera_rig(node)
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    body = Collector(node, PointCloud2, '/perception/body_points', latched_qos())
    status = Collector(node, String, '/perception_node/status', 50)
    wait_until(lambda: publishers['colour'].get_subscription_count(), 60, message='perception_node subscriptions')
    stamps = []

    def refused_with_a_body():
        stamps.append(_publish_frame(node, publishers, frame, grippers))
        reasons = {(json.loads(m.data).get('reason'), json.loads(m.data).get('stamp_ns'))
                   for m in status.matching(lambda m: True)}
        return body.count() and any(reason == 'no_garment_pixels' and stamp in stamps for reason, stamp in reasons)
    wait_until(refused_with_a_body, 30, interval_s=0.2, message=f'a body and a no_garment_pixels status; log:\n'
                                                               f'{perception.output[-2000:]}')
    assert opening.count() == 0
    body_points = pointcloud2_to_xyz(body.last())
    assert body_points[:, 2].min() > 0.65 - 0.01      # the head (top at 0.66 m), not the band at 0.55 m

    # Colour parameters are checked: a hue out of range and a range list of the wrong length are refused.
    for name, value in (('garment_hue_min', 200), ('garment_extra_hsv_ranges', [1, 2, 3, 4, 5])):
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        result = call_service(node, SetParameters, '/perception_node/set_parameters', request).results[0]
        assert not result.successful, name

    answer = call_service(node, Trigger, '/perception_node/calibrate_garment', Trigger.Request())
    assert answer.success, answer.message
    hue = call_service(node, GetParameters, '/perception_node/get_parameters',
                       GetParameters.Request(names=['garment_hue_min', 'garment_hue_max'])).values
    assert 95 <= hue[0].integer_value <= 113 <= hue[1].integer_value <= 130   # blue: OpenCV hue 113

    def found():
        _publish_frame(node, publishers, frame, grippers)
        return opening.count()
    wait_until(found, 30, interval_s=0.2, message=f'an opening after calibration; log:\n{perception.output[-2000:]}')
    points = pointcloud2_to_xyz(opening.last())
    to_curve = np.linalg.norm(points[:, None] - band.curve(2000)[None], axis=2).min(axis=1)
    assert to_curve.mean() < 0.008
    published = [json.loads(m.data) for m in status.matching(lambda m: json.loads(m.data).get('source'))]
    assert published and published[-1]['stamp_ns'] == opening.last().header.stamp.sec * 10 ** 9 + \
        opening.last().header.stamp.nanosec
    assert 0.005 < published[-1]['body_clearance_margin_m'] < 0.03     # half the point spacing + 5 mm
    assert 0 < published[-1]['body_sample_gap_m'] == pytest.approx(published[-1]['body_clearance_margin_m'] - 0.005)


def test_compressed_camera_topics_as_a_robots_bag_holds_them(processes, ros_node):
    """image_transport's compressed colour (jpeg) and compressedDepth (png) on .../compressed and
    .../compressedDepth, as many recorded bags hold the camera, give the opening as raw images do."""
    from sensor_msgs.msg import CompressedImage
    from garment_insertion_ros.perception.appearance import SKIN_TONES
    from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, Sphere, render
    from garment_insertion_ros.ros.camera_info import Intrinsics as RosIntrinsics, intrinsics_to_camera_info
    from garment_insertion_ros.ros.compressed_image import metres_to_compressed_depth, rgb_to_compressed
    from garment_insertion_ros.ros.poses import positions_to_pose_array

    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.13, 0.13), height=0.03, look='red')
    grippers = band.curve(2)
    frame = render([band, Sphere((0.0, 0.0, 0.75), 0.09, SKIN_TONES[2], skin=True)]
                   + [Sphere(tuple(p), 0.0075, GRIPPER_RGB) for p in grippers], level='realistic', seed=5)
    perception = start_node(processes, 'perception_node', {'colour_transport': 'compressed',
                                                           'depth_transport': 'compressedDepth'})
    node = ros_node('compressed_camera')
    publishers = _camera_rig(node)
    publishers['colour'] = node.create_publisher(CompressedImage, '/camera/color/image_raw/compressed',
                                                 sensor_data_qos())
    publishers['depth'] = node.create_publisher(CompressedImage,
                                                '/camera/aligned_depth_to_color/image_raw/compressedDepth',
                                                sensor_data_qos())
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    wait_until(lambda: publishers['colour'].get_subscription_count() and publishers['depth'].get_subscription_count(),
               60, message='perception_node subscribed to the compressed topics')
    colour = rgb_to_compressed(frame.rgb, 'jpeg', 'camera_color_optical_frame')
    depth = metres_to_compressed_depth(frame.depth, '16UC1', 'camera_color_optical_frame')

    def found():
        stamp = node.get_clock().now().to_msg()
        publishers['grippers'].publish(positions_to_pose_array(grippers, 'base', stamp))
        publishers['info'].publish(intrinsics_to_camera_info(RosIntrinsics.from_any(frame.intrinsics),
                                                             'camera_color_optical_frame', stamp))
        colour.header.stamp = depth.header.stamp = stamp
        publishers['colour'].publish(colour)
        publishers['depth'].publish(depth)
        return opening.count()
    wait_until(found, 30, interval_s=0.2, message=f'an opening from compressed images; log:\n{perception.output[-2000:]}')
    points = pointcloud2_to_xyz(opening.last())
    to_curve = np.linalg.norm(points[:, None] - band.curve(2000)[None], axis=2).min(axis=1)
    assert to_curve.mean() < 0.008
