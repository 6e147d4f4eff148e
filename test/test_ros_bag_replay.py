"""The shipped bags (bags/, recorded from fake_robot_node by bags/record_bags.sh) replayed through
perception_node: the opening it extracts from recorded frames must match the recorded ground truth."""
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import sensor_data_qos
from helpers.polling import wait_until

BAGS = Path(__file__).resolve().parents[1] / 'bags'
CAMERA_TOPICS = {'/camera/color/image_raw', '/camera/aligned_depth_to_color/image_raw',
                 '/camera/color/camera_info', '/camera/pose'}
GROUND_TRUTH = '/sim/opening_points'
# Best-effort frames may be dropped when perception is starved of CPU; a handful still shows the quality.
MIN_FRAMES = 5


def _stamp(msg):
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def _nearest_mean_m(points, reference):
    return float(np.linalg.norm(points[:, None, :] - reference[None], axis=-1).min(axis=1).mean())


@pytest.mark.parametrize('scenario', ['scarf_head', 'sleeve_hand'])
def test_shipped_bag_is_small_and_has_camera_and_ground_truth(scenario):
    bag = BAGS / scenario
    assert sum(f.stat().st_size for f in bag.iterdir()) < 5_000_000
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert CAMERA_TOPICS | {GROUND_TRUTH, '/sim/body_points'} <= set(counts)
    assert counts['/camera/color/image_raw'] >= 20 and counts[GROUND_TRUTH] >= 20


@pytest.mark.parametrize('scenario, scale_m', [('scarf_head', 0.085), ('sleeve_hand', 0.075)])
def test_bag_replay_through_perception_matches_the_recorded_ground_truth(scenario, scale_m, processes, ros_node):
    perception = processes.python('-m', 'garment_insertion_ros.nodes.perception_node')
    node = ros_node('replay_check')
    perceived, truth, status = [], {}, []
    node.create_subscription(String, '/perception/status', lambda m: status.append(m.data), 10)
    node.create_subscription(PointCloud2, '/perception/opening_points', perceived.append, sensor_data_qos())
    # Best effort matches whatever QoS the player replays (the recorded one). Every played topic gets a
    # subscriber, so the player's wait for subscribers ends as soon as perception_node is up.
    node.create_subscription(PointCloud2, GROUND_TRUTH, lambda m: truth.setdefault(_stamp(m), m), sensor_data_qos())
    node.create_subscription(PointCloud2, '/sim/body_points', lambda _: None, sensor_data_qos())
    node.create_subscription(String, '/sim/task_status', lambda _: None, sensor_data_qos())
    node.create_subscription(PoseArray, '/ee_poses', lambda _: None, sensor_data_qos())

    player = processes.script('bag_player_node', '--ros-args', '-p', f'bag:={BAGS / scenario}', '-p', 'rate:=1.0',
                              '-p', 'wait_for_subscribers_s:=60.0')
    assert player.wait(timeout_s=120) == 0, player.output
    try:
        wait_until(lambda: len(perceived) >= MIN_FRAMES, 30, message='perceived openings from the replay')
    except AssertionError as exc:
        raise AssertionError(f'{exc}; perception status {status[-1:]}, log:\n{perception.output}') from None

    errors = [_nearest_mean_m(pointcloud2_to_xyz(msg), pointcloud2_to_xyz(truth[_stamp(msg)]))
              for msg in perceived if _stamp(msg) in truth]
    assert len(errors) >= MIN_FRAMES, 'perceived openings must carry the recorded frames\' stamps'
    print(f'{scenario}: replayed opening error median {1000 * np.median(errors):.1f} mm over {len(errors)} frames')
    assert np.median(errors) < 0.18 * scale_m  # 15 mm at the scarf's 85 mm radius, as on the live camera
