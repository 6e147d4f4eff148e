"""The shipped bags (bags/, moving episodes recorded by bags/record_bags.sh: fake_robot_node driven by
perception_node + dynamics_node + mpc_node) replayed through perception_node: the opening it extracts
from the recorded frames must match the recorded ground truth of the same frames, across the motion."""
import json
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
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
EPISODE_TOPICS = {GROUND_TRUTH, '/sim/body_points', '/sim/task_status', '/ee_poses', '/bimanual_target'}
# What perception_node needs (camera, its pose, the grippers that anchor the ordering), plus the truth.
REPLAYED = sorted(CAMERA_TOPICS | {'/ee_poses', GROUND_TRUTH})
# bag -> opening radius (m) of its scenario (config/scenes/<bag>.yaml)
SCALES = {'gown_head': 0.13, 'jacket_hand': 0.12}
# The opening's centroid must travel at least this many opening radii over a bag (a static bag: ~0).
MIN_TRAVEL_RADII = 0.5
# Limits (mm) on the mean over the matched frames of
#  point: a frame's mean distance between perceived and true opening points, point by point, with the
#         perceived ring relabelled (cyclic shift, direction) to the simulator's column order: perception
#         numbers the ring its own way (grasped points pinned to its own indices, the direction from the
#         sense of rotation seen from the camera, which flips in jacket_hand);
#  curve: a frame's mean distance of the perceived points from the true opening curve (the closed polyline).
# Measured on the shipped seed-0 bags with the perception of d1a6172 (2 busy cores, 3 replays each):
# gown_head point 10.3, curve 6.7-6.8 (6 mm at rest, up to 20 mm per point around the head); jacket_hand
# point 23.3-23.5, curve 7.8 (about 9 mm at rest, up to 88 mm per point while the hand occludes the
# armhole: the whole-ring fallback, a known limitation in the README).
# With the inner-contour hand perception (5db926f), round 3, six replays: jacket_hand point 29.2-37.2,
# curve 9.4-11.7 mm, 107-140 of 143 frames. The middle third (the occlusion) is 52-55 mm in every replay;
# the first third is 8-9 mm when perception sees nearly every frame and 20-43 mm when it misses early
# ones, because those change how it numbers the ring from the start. The limits leave room for that.
MAX_MEAN_ERROR_MM = {'gown_head': {'point': 15.0, 'curve': 10.0},
                     'jacket_hand': {'point': 45.0, 'curve': 15.0}}
# The matched frames must span this share of the ground truth's travel (not only the first frames).
MIN_SPAN_OF_TRAVEL = 0.8
# Best-effort frames may be dropped when perception is starved of CPU; this share must still come through.
MIN_SHARE_OF_FRAMES = 0.3


def _stamp(msg):
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def _densify_closed(points, per_segment=20):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def _recorded(bag, topics):
    """{topic: [deserialized message, ...]} in recording order."""
    types = {GROUND_TRUTH: PointCloud2, '/sim/task_status': String}
    out = {topic: [] for topic in topics}
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        for connection, _, raw in reader.messages(connections=connections):
            out[connection.topic].append(deserialize_message(bytes(raw), types[connection.topic]))
    return out


def _wait_until_quiet(messages, quiet_s=1.0, max_s=10.0):
    """Let perception finish the last replayed frames: until no new message for quiet_s (at most max_s)."""
    deadline, count, changed = time.monotonic() + max_s, len(messages), time.monotonic()
    while time.monotonic() < deadline and time.monotonic() - changed < quiet_s:
        time.sleep(0.05)
        if len(messages) != count:
            count, changed = len(messages), time.monotonic()


def _relabelled(points, shift, reverse):
    """The ordered ring ``points`` relabelled: reversed, then index i -> i + shift."""
    return np.roll(points[::-1] if reverse else points, shift, axis=0)


def _best_labelling(seen, true):
    """(shift, reverse) that brings the perceived ordering closest to the simulator's column order."""
    options = [(shift, reverse) for reverse in (False, True) for shift in range(len(seen))]
    return min(options, key=lambda o: np.linalg.norm(_relabelled(seen, *o) - true, axis=1).mean())


def _travel(centroids):
    """Largest distance (m) of any centroid from the first one."""
    return float(np.linalg.norm(centroids - centroids[0], axis=1).max())


@pytest.mark.parametrize('scenario', sorted(SCALES))
def test_shipped_bag_is_small_and_holds_a_moving_episode(scenario):
    bag = BAGS / scenario
    assert sum(f.stat().st_size for f in bag.iterdir()) < 5_000_000
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert CAMERA_TOPICS | EPISODE_TOPICS <= set(counts)
    assert counts['/camera/color/image_raw'] >= 50 and counts[GROUND_TRUTH] >= 50
    assert counts['/bimanual_target'] >= 5
    recorded = _recorded(bag, {GROUND_TRUTH, '/sim/task_status'})
    centroids = np.array([pointcloud2_to_xyz(m).mean(axis=0) for m in recorded[GROUND_TRUTH]])
    assert _travel(centroids) > MIN_TRAVEL_RADII * SCALES[scenario], 'the bag must hold a moving episode'
    last = json.loads(recorded['/sim/task_status'][-1].data)
    assert last['success'] and last['step'] == counts['/bimanual_target']  # a whole episode, to its end


@pytest.mark.parametrize('scenario', sorted(SCALES))
def test_bag_replay_through_perception_matches_the_ground_truth_across_the_motion(scenario, processes, ros_node):
    scale = SCALES[scenario]
    perception = processes.python('-m', 'garment_insertion_ros.nodes.perception_node')
    node = ros_node('replay_check')
    perceived, status = [], []
    node.create_subscription(String, '/perception_node/status', lambda m: status.append(m.data), 10)
    node.create_subscription(PointCloud2, '/perception/opening_points', perceived.append, sensor_data_qos())
    # Best effort matches whatever QoS the player replays (the recorded one). Every played topic gets a
    # subscriber, so the player's wait for subscribers ends as soon as perception_node is up. The truth
    # is read from the bag itself below (no frame of it lost on the way).
    node.create_subscription(PointCloud2, GROUND_TRUTH, lambda _: None, sensor_data_qos())

    player = processes.script('bag_player_node', '--ros-args', '-p', f'bag:={BAGS / scenario}', '-p', 'rate:=1.0',
                              '-p', 'topics:=[' + ','.join(REPLAYED) + ']', '-p', 'wait_for_subscribers_s:=60.0')
    assert player.wait(timeout_s=120) == 0, player.output
    recorded = _recorded(BAGS / scenario, {GROUND_TRUTH})[GROUND_TRUTH]
    try:
        wait_until(lambda: len(perceived) >= MIN_SHARE_OF_FRAMES * len(recorded), 30,
                   message='perceived openings from the replay')
    except AssertionError as exc:
        raise AssertionError(f'{exc}; perception status {status[-1:]}, log:\n{perception.output}') from None
    _wait_until_quiet(perceived)

    recorded_by_stamp = {_stamp(m): pointcloud2_to_xyz(m) for m in recorded}
    matched = [(index, pointcloud2_to_xyz(msg), recorded_by_stamp[_stamp(msg)])
               for index, msg in enumerate(perceived) if _stamp(msg) in recorded_by_stamp]
    assert len(matched) >= MIN_SHARE_OF_FRAMES * len(recorded), \
        f'perceived openings must carry the recorded frames\' stamps ({len(matched)} of {len(recorded)} matched)'
    assert all(seen.shape == true.shape for _, seen, true in matched)
    labellings = [_best_labelling(seen, true) for _, seen, true in matched]
    point_mm = np.array([1000 * np.linalg.norm(_relabelled(seen, *labelling) - true, axis=1).mean()
                         for (_, seen, true), labelling in zip(matched, labellings)])
    curve_mm = np.array([1000 * np.linalg.norm(seen[:, None] - _densify_closed(true)[None], axis=2).min(axis=1).mean()
                         for _, seen, true in matched])
    truth_centroids = np.array([points.mean(axis=0) for points in recorded_by_stamp.values()])
    matched_truth = np.array([true.mean(axis=0) for _, _, true in matched])
    seen_centroids = np.array([seen.mean(axis=0) for _, seen, _ in matched])
    thirds = [f'{part.mean():.1f}' for part in np.array_split(point_mm, 3)]
    flips = sum(a[1] != b[1] for a, b in zip(labellings, labellings[1:]))
    print(f'{scenario}: {len(matched)} of {len(recorded)} frames; mean point error {point_mm.mean():.1f} mm '
          f'(median {np.median(point_mm):.1f}, max {point_mm.max():.1f}; by third of the episode {", ".join(thirds)}); '
          f'mean distance to the true curve {curve_mm.mean():.1f} mm; ordering direction flips {flips}; truth '
          f'travels {1000 * _travel(truth_centroids):.0f} mm, matched frames span {1000 * _travel(matched_truth):.0f}'
          f' mm, perceived opening {1000 * _travel(seen_centroids):.0f} mm')
    # The opening moves over the bag, the compared frames cover that motion and the perceived opening
    # follows it (a static bag fails all three).
    travel = _travel(truth_centroids)
    assert travel > MIN_TRAVEL_RADII * scale
    assert _travel(matched_truth) > MIN_SPAN_OF_TRAVEL * travel
    assert _travel(seen_centroids) > MIN_SPAN_OF_TRAVEL * travel
    # ... and matches the truth over the whole motion.
    limits = MAX_MEAN_ERROR_MM[scenario]
    assert point_mm.mean() < limits['point'], f'mean opening-point error {point_mm.mean():.1f} mm'
    assert curve_mm.mean() < limits['curve'], f'mean distance to the true opening curve {curve_mm.mean():.1f} mm'
