"""A bag as a robot records its camera, written by another tool (rosbags, no QoS metadata), replayed with
``garment-insertion play`` into perception_node, both real processes over DDS: compressed colour (jpeg) and
compressedDepth (png) topics, an unrectified wide-lens image with its D in CameraInfo, the camera's mounting
only in /tf_static (tf2_msgs, which this Python does not have), the grippers on /ee_poses."""
import numpy as np
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2

from garment_insertion_ros.perception.appearance import SKIN_TONES
from garment_insertion_ros.perception.geometry import Intrinsics, transform_points
from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, Sphere, render
from garment_insertion_ros.ros.camera_info import intrinsics_to_camera_info
from garment_insertion_ros.ros.compressed_image import metres_to_compressed_depth, rgb_to_compressed
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.poses import positions_to_pose_array
from garment_insertion_ros.ros.qos import sensor_data_qos
from garment_insertion_ros.sim.geometry import quat_from_axis_angle, quat_to_matrix
from helpers.lens import WIDE_LENS, through_lens
from helpers.polling import wait_until
from node_fixtures import Collector, start_node

import cv2

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
OPTICAL = 'camera_color_optical_frame'
# base -> camera_link (a camera on a mast, looking down and forward), camera_link -> optical (REP 103)
MOUNT = [('base', 'camera_link', (0.35, -0.1, 1.2), quat_from_axis_angle((0, 1, 0), 1.2)),
         ('camera_link', OPTICAL, (0.0, 0.015, 0.0), (-0.5, 0.5, -0.5, 0.5))]


def base_T_optical():
    matrix = np.eye(4)
    for _, _, translation, rotation in MOUNT:
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = quat_to_matrix(np.asarray(rotation, float)), translation
        matrix = matrix @ step
    return matrix


def tf_static_cdr():
    types = TYPESTORE.types
    stamped = [types['geometry_msgs/msg/TransformStamped'](
        header=types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](sec=100, nanosec=0),
                                            frame_id=parent),
        child_frame_id=child,
        transform=types['geometry_msgs/msg/Transform'](
            translation=types['geometry_msgs/msg/Vector3'](x=t[0], y=t[1], z=t[2]),
            rotation=types['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])))
        for parent, child, t, q in MOUNT]
    return bytes(TYPESTORE.serialize_cdr(types['tf2_msgs/msg/TFMessage'](transforms=stamped), 'tf2_msgs/msg/TFMessage'))


def write_robot_bag(path, frames=20):
    """The bag, and the band's true centre line in the base frame."""
    band = Band(centre=(0.04, 0.02, 0.55), semi_axes=(0.13, 0.12), height=0.03, look='red')
    grippers_camera = band.curve(2)
    frame = render([band, Sphere((0.04, 0.02, 0.75), 0.09, SKIN_TONES[0], skin=True)]
                   + [Sphere(tuple(p), 0.0075, GRIPPER_RGB) for p in grippers_camera], level='realistic', seed=7)
    pinhole = Intrinsics.from_any(frame.intrinsics)
    lens = Intrinsics(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, pinhole.width, pinhole.height,
                      WIDE_LENS, 'plumb_bob')
    rgb = through_lens(frame.rgb, pinhole, WIDE_LENS, cv2.INTER_LINEAR)
    depth = through_lens(frame.depth, pinhole, WIDE_LENS, cv2.INTER_NEAREST)
    grippers_base = transform_points(grippers_camera, base_T_optical())
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}

        def write(topic, type_name, stamp_ns, raw):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, type_name, typestore=TYPESTORE)
            writer.write(connections[topic], stamp_ns, raw)
        write('/tf_static', 'tf2_msgs/msg/TFMessage', int(100e9), tf_static_cdr())
        for i in range(frames):
            stamp = int(100e9 + i * 1e8 + 1e6)
            write('/ee_poses', 'geometry_msgs/msg/PoseArray', stamp - 1_000_000,
                  serialize_message(positions_to_pose_array(grippers_base, 'base', stamp - 1_000_000)))
            write('/camera/color/camera_info', 'sensor_msgs/msg/CameraInfo', stamp,
                  serialize_message(intrinsics_to_camera_info(lens, OPTICAL, stamp)))
            write('/camera/color/image_raw/compressed', 'sensor_msgs/msg/CompressedImage', stamp,
                  serialize_message(rgb_to_compressed(rgb, 'jpeg', OPTICAL, stamp)))
            write('/camera/aligned_depth_to_color/image_raw/compressedDepth', 'sensor_msgs/msg/CompressedImage',
                  stamp, serialize_message(metres_to_compressed_depth(depth, '16UC1', OPTICAL, stamp)))
    return path, transform_points(band.curve(2000), base_T_optical())


def test_a_robots_compressed_wide_lens_bag_with_tf_static_replays_through_perception(tmp_path, processes, ros_node):
    bag, truth_base = write_robot_bag(tmp_path / 'robot_bag')
    perception = start_node(processes, 'perception_node', {'colour_transport': 'compressed',
                                                           'depth_transport': 'compressedDepth'})
    node = ros_node('robot_bag_check')
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    # The bag lasts 2 s and the openings are best effort: the collector must have found perception_node first.
    wait_until(lambda: node.count_publishers('/perception/opening_points'), 60, message="perception_node's openings")
    player = processes.script('garment-insertion', 'play', bag, '--camera-pose-from-tf', 'base', OPTICAL,
                              '--wait-for-subscribers', '60')
    assert player.wait(120) == 0, player.output
    assert 'leaving /tf_static out' in player.output
    wait_until(lambda: opening.count() >= 3, 30,
               message=f'openings from the replayed bag; player:\n{player.output}\nperception:\n{perception.output[-2000:]}')
    errors = []
    for msg in opening.matching(lambda m: True):
        assert msg.header.frame_id == 'base'
        points = pointcloud2_to_xyz(msg)
        errors.append(np.linalg.norm(points[:, None] - truth_base[None], axis=2).min(axis=1).mean())
    print(f'opening error from the replayed robot bag: median {np.median(errors) * 1e3:.1f} mm over {len(errors)} frames')
    assert np.median(errors) < 0.006, f'opening error {np.round(np.array(errors) * 1e3, 1)} mm'
