"""Real DDS: a PointCloud2 crosses process boundaries both ways; the QoS profiles behave as promised."""
from pathlib import Path

import numpy as np
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.ros.pointcloud import pack_rgb, pointcloud2_to_structured, xyz_to_pointcloud2
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until

ECHO_SCRIPT = Path(__file__).parent / 'helpers' / 'cloud_echo.py'


def test_pointcloud2_round_trip_between_two_processes(processes, ros_node):
    rng = np.random.default_rng(3)
    points = rng.normal(size=(48, 64, 3)).astype(np.float32)
    points[0, 0] = np.nan
    colours = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    sent = xyz_to_pointcloud2(points, 'camera', stamp=123_456_789, extra_fields={'rgb': pack_rgb(colours)})

    echo = processes.python(str(ECHO_SCRIPT))
    echo.wait_for_line('cloud_echo ready', timeout_s=60)
    node = ros_node('cloud_sender')
    received = []
    node.create_subscription(PointCloud2, '/cloud_out', received.append, command_qos())
    publisher = node.create_publisher(PointCloud2, '/cloud_in', command_qos())
    wait_until(lambda: publisher.get_subscription_count() > 0, 60, message='the echo process to subscribe')

    def echoed():
        if not received:
            publisher.publish(sent)  # republish until the echo's publisher has matched us too
        return received
    wait_until(echoed, 60, interval_s=0.25, message='the echoed cloud')
    echo.stop()

    back = received[0]
    assert (back.height, back.width, back.header.frame_id) == (48, 64, 'camera')
    assert back.header.stamp.nanosec == 123_456_789
    cloud = pointcloud2_to_structured(back)
    np.testing.assert_array_equal(np.stack([cloud['x'], cloud['y'], cloud['z']], axis=-1), points)
    np.testing.assert_array_equal(cloud['rgb'].view(np.uint32), pack_rgb(colours).view(np.uint32))
    assert not back.is_dense


def test_latched_qos_reaches_a_late_subscriber(ros_node):
    publisher_node = ros_node('latched_publisher')
    publisher = publisher_node.create_publisher(String, '/body', latched_qos())
    publisher.publish(String(data='body cloud'))
    late = []
    ros_node('late_subscriber').create_subscription(String, '/body', late.append, latched_qos())
    wait_until(lambda: late, 30, message='the latched message')
    assert late[0].data == 'body cloud'


def test_sensor_data_subscriber_matches_a_reliable_publisher(ros_node):
    """Perception subscribes best effort; it must still hear a reliable source such as the bag player."""
    node = ros_node('qos_matching')
    reliable_publisher = node.create_publisher(String, '/matching', command_qos())
    heard = []
    node.create_subscription(String, '/matching', heard.append, sensor_data_qos())
    wait_until(lambda: reliable_publisher.get_subscription_count() == 1, 30, message='best-effort sub to match')
    wait_until(lambda: heard or reliable_publisher.publish(String(data='frame')), 30, interval_s=0.1,
               message='a message through the mixed-QoS pair')
    assert heard[0].data == 'frame'
