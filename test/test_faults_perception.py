"""perception_node under bad camera input (real process): missing CameraInfo, wrong encodings, size
mismatches, truncated data, frames without an opening, all at full rate -> a clear rate-limited error,
no crash, no publication; a good frame afterwards is processed as usual."""
import json
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.time import Time
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.perception.synthetic import Band, Sphere, render
from garment_insertion_ros.ros.camera_info import Intrinsics, intrinsics_to_camera_info
from garment_insertion_ros.ros.image import metres_to_depth_image, numpy_to_image
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, start_node


def _good_frame():
    """A red band (the garment) around a head-sized sphere, seen from 0.7 m (camera at the origin)."""
    return render([Band(centre=(0.0, 0.0, 0.6), axis=(0.0, 0.0, 1.0), semi_axes=(0.085, 0.085), height=0.03),
                   Sphere(centre=(0.0, 0.0, 0.75), radius=0.07)], width=320, height=240)


def _messages(frame, stamp, frame_id='camera_color_optical_frame'):
    colour = numpy_to_image(frame.rgb, 'rgb8', frame_id, stamp)
    depth = metres_to_depth_image(frame.depth, '16UC1', frame_id, stamp)
    return colour, depth


def test_bad_camera_input_is_reported_rate_limited_without_crash_or_publication(processes, ros_node):
    perception = start_node(processes, 'perception_node', {'output_frame': 'camera', 'error_log_period_s': 1.0})
    node = ros_node('camera_attacker')
    colour_pub = node.create_publisher(Image, '/camera/color/image_raw', sensor_data_qos())
    depth_pub = node.create_publisher(Image, '/camera/aligned_depth_to_color/image_raw', sensor_data_qos())
    info_pub = node.create_publisher(CameraInfo, '/camera/color/camera_info', sensor_data_qos())
    node.create_publisher(PoseStamped, '/camera/pose', latched_qos())
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    status = Collector(node, String, '/perception_node/status', 10)
    wait_until(lambda: colour_pub.get_subscription_count() and depth_pub.get_subscription_count(), 60,
               message='perception_node subscriptions')
    frame = _good_frame()
    clock = node.get_clock()

    # 1. good images but no CameraInfo yet
    def without_info():
        colour, depth = _messages(frame, clock.now().to_msg())
        colour_pub.publish(colour)
        depth_pub.publish(depth)
        last = status.last()
        return last is not None and 'CameraInfo' in (json.loads(last.data).get('last_error') or '')
    wait_until(without_info, 30, interval_s=0.05, message='the missing-CameraInfo error')

    # 2. garbage at full rate, with a valid CameraInfo
    info = intrinsics_to_camera_info(Intrinsics.from_any(frame.intrinsics), 'camera_color_optical_frame')
    small = render([Sphere(centre=(0.0, 0.0, 0.75), radius=0.07)], width=160, height=120)
    no_garment = render([Sphere(centre=(0.0, 0.0, 0.75), radius=0.07)], width=320, height=240)
    def bad_pairs(stamp):
        colour, depth = _messages(frame, stamp)
        mono = numpy_to_image(frame.rgb[..., 0].copy(), 'mono8', 'camera_color_optical_frame', stamp)
        wrong_depth = numpy_to_image(frame.rgb, 'rgb8', 'camera_color_optical_frame', stamp)
        small_depth = _messages(small, stamp)[1]
        truncated = _messages(frame, stamp)[1]
        truncated.data = truncated.data[:-100]
        return [(mono, depth), (colour, wrong_depth), (colour, small_depth), (colour, truncated),
                _messages(no_garment, stamp)]

    # Each bad pair gets its own stamp, 0.1 s apart (beyond sync_tolerance_s), so that the node can only
    # pair a colour image with the depth image sent with it, never good halves of two different pairs.
    end, rounds = time.monotonic() + 4.0, 0
    while time.monotonic() < end:
        info_pub.publish(info)
        for kind in range(5):
            stamp = Time(nanoseconds=clock.now().nanoseconds + kind * 100_000_000).to_msg()
            bad_colour, bad_depth = bad_pairs(stamp)[kind]
            colour_pub.publish(bad_colour)
            depth_pub.publish(bad_depth)
        rounds += 1
        time.sleep(0.01)
    assert perception.popen.poll() is None, f'perception_node died:\n{perception.output}'
    # The burst may reach the node's keep-last queues only in part: each kind once more, spaced out.
    for kind in range(5):
        bad_colour, bad_depth = bad_pairs(clock.now().to_msg())[kind]
        colour_pub.publish(bad_colour)
        depth_pub.publish(bad_depth)
        time.sleep(0.3)
    expected_kinds = ("encoding 'mono8'", "'rgb8' is not a REP 118 depth encoding", 'sizes differ',
                      'bytes, expected', 'opening not found')

    def errors():
        return [line for line in perception.lines if '[ERROR]' in line]
    wait_until(lambda: all(expected in ' '.join(errors()) for expected in expected_kinds), 10,
               message=f'an error line for each bad kind {expected_kinds} (errors so far: {errors()[-6:]})')
    assert opening.count() == 0, 'published an opening from bad input'
    assert len(errors()) < 60, f'{len(errors())} error lines for {rounds} rounds of 5 bad frames: not rate-limited'
    assert perception.popen.poll() is None, f'perception_node died:\n{perception.output}'

    # 3. a good frame is processed again
    def good():
        colour, depth = _messages(frame, clock.now().to_msg())
        info_pub.publish(info)
        colour_pub.publish(colour)
        depth_pub.publish(depth)
        return opening.count()
    wait_until(good, 30, interval_s=0.1, message=f'an opening from a good frame; log:\n{perception.output[-3000:]}')
    assert opening.last().header.frame_id == 'camera_color_optical_frame'


def test_a_frame_before_the_first_camera_info_is_held_not_dropped(processes, ros_node):
    """Issue #16: frame 0 was rejected ('no valid CameraInfo ... received yet') when its CameraInfo arrived a
    moment after the images (2 of 7 bag replays). It is held for camera_info_wait_s and processed then."""
    start_node(processes, 'perception_node', {'output_frame': 'camera'})
    node = ros_node('late_camera_info')
    colour_pub = node.create_publisher(Image, '/camera/color/image_raw', sensor_data_qos())
    depth_pub = node.create_publisher(Image, '/camera/aligned_depth_to_color/image_raw', sensor_data_qos())
    info_pub = node.create_publisher(CameraInfo, '/camera/color/camera_info', sensor_data_qos())
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    wait_until(lambda: colour_pub.get_subscription_count() and depth_pub.get_subscription_count()
               and info_pub.get_subscription_count(), 60, message='perception_node subscriptions')
    time.sleep(1.0)                      # let discovery settle both ways before the one frame goes out
    frame = _good_frame()
    stamp = node.get_clock().now().to_msg()
    colour, depth = _messages(frame, stamp)
    colour_pub.publish(colour)
    depth_pub.publish(depth)
    time.sleep(0.3)
    info_pub.publish(intrinsics_to_camera_info(Intrinsics.from_any(frame.intrinsics), 'camera_color_optical_frame'))
    first = wait_until(opening.last, 15, message='the opening of the frame sent before the CameraInfo')
    assert (first.header.stamp.sec, first.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
