"""fake_robot_node as a real process over DDS: sensors and state published, targets followed or refused,
reset and start/pause services."""
import json
import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2
from std_msgs.msg import Header, String
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_srvs.srv import SetBool, Trigger

from garment_insertion_ros.ros.image import depth_to_metres, image_to_numpy
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, start_node

START_TIMEOUT_S = 60.0     # a loaded 2-core machine: imports + scene build take seconds
MOTION_TIMEOUT_S = 30.0


def positions(msg):
    return np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])


def pose_array(points, frame_id='base'):
    """Stamped now: the robot refuses a target older than max_target_age_s or not stamped."""
    msg = PoseArray()
    msg.header.frame_id = frame_id
    msg.header.stamp = Time(nanoseconds=time.time_ns()).to_msg()
    for point in points:
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in point)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


@pytest.fixture
def robot_process(processes):
    process = start_node(processes, 'fake_robot_node', {
        'scene': 'scarf_head', 'seed': 0, 'camera_rate_hz': 5.0, 'status_rate_hz': 5.0,
        'depth_encoding': '32FC1', 'max_travel': 2.0, 'log_period_s': 0.5})
    yield process
    process.kill()


def test_fake_robot_node_end_to_end(robot_process, ros_node):
    node = ros_node('fake_robot_test')
    ee = Collector(node, PoseArray, '/ee_poses', sensor_data_qos())
    left = Collector(node, PoseStamped, '/left_arm/ee_pose', sensor_data_qos())
    joints = Collector(node, JointState, '/joint_states', sensor_data_qos())
    colour = Collector(node, Image, '/camera/color/image_raw', sensor_data_qos())
    depth = Collector(node, Image, '/camera/aligned_depth_to_color/image_raw', sensor_data_qos())
    info = Collector(node, CameraInfo, '/camera/color/camera_info', sensor_data_qos())
    camera_pose = Collector(node, PoseStamped, '/camera/pose', latched_qos())
    opening = Collector(node, PointCloud2, '/sim/opening_points', sensor_data_qos())
    body = Collector(node, PointCloud2, '/sim/body_points', latched_qos())
    status = Collector(node, String, '/sim/task_status', 10)
    verdicts = Collector(node, String, '/robot/command_status', 10)
    target_pub = node.create_publisher(PoseArray, '/bimanual_target', command_qos())
    left_target_pub = node.create_publisher(PoseStamped, '/left_arm/target_pose', command_qos())
    heartbeat_pub = node.create_publisher(Header, '/robot/heartbeat', command_qos())   # as a planner does
    node.create_timer(0.1, lambda: heartbeat_pub.publish(Header(stamp=node.get_clock().now().to_msg())))

    def latest_status():
        return json.loads(status.last().data) if status.count() else {}

    def verdicts_since(count):
        return [json.loads(m.data) for m in verdicts.messages[count:]]

    def refusals_settled(quiet_s=1.0):
        """No new refusal counted for ``quiet_s``."""
        before = latest_status().get('commands_refused')
        time.sleep(quiet_s)
        return latest_status().get('commands_refused') == before

    def positions_at_rest():
        """The tool positions once the joints report zero velocity (and a few ee poses later, since the
        ee poses of a tick arrive after its joint state)."""
        wait_until(lambda: not any(joints.last().velocity), 10.0, message='joints at rest')
        count = ee.count()
        wait_until(lambda: ee.count() >= count + 3, 10.0, message='ee poses after the joints came to rest')
        return positions(ee.last())

    # --- sensors and state --------------------------------------------------------------------------
    wait_until(lambda: all(c.count() for c in (ee, left, joints, colour, depth, info, camera_pose, opening, body,
                                               status)), START_TIMEOUT_S, message='every fake robot topic')
    state = joints.last()
    assert len(state.name) == 14 and state.name[0] == 'left_s0' and state.name[-1] == 'right_w2'
    assert len(state.position) == 14 and all(math.isfinite(v) for v in state.position)
    rgb = image_to_numpy(colour.last())
    assert colour.last().encoding == 'rgb8' and rgb.shape == (480, 640, 3)
    assert colour.last().header.frame_id == 'camera_color_optical_frame'
    metres = depth_to_metres(depth.last())
    assert depth.last().encoding == '32FC1' and metres.shape == (480, 640)
    assert 0.3 < np.nanmedian(metres) < 2.0, 'depth in metres at the scene scale'
    assert info.last().k[0] > 0 and info.last().width == 640
    assert camera_pose.last().header.frame_id == 'base'
    cloud = pointcloud2_to_xyz(opening.last())
    assert opening.last().header.frame_id == 'base' and cloud.shape[1] == 3 and np.all(np.isfinite(cloud))
    assert ee.last().header.frame_id == 'base'
    start = positions(ee.last())
    assert start[0, 1] > start[1, 1], 'left arm on +y'
    # The ground-truth opening hangs between the grippers, in metres in the base frame.
    assert np.linalg.norm(cloud.mean(axis=0)[:2] - start.mean(axis=0)[:2]) < 0.1

    # --- an accepted target is followed ---------------------------------------------------------------
    target = start + [0.0, 0.0, -0.03]
    wait_until(lambda: target_pub.get_subscription_count() > 0, 10.0, message='target subscriber')
    seen = verdicts.count()
    target_pub.publish(pose_array(target))
    wait_until(lambda: np.abs(positions(ee.last()) - target).max() < 0.003, MOTION_TIMEOUT_S,
               message='ee poses converging on the target')
    assert any(v['accepted'] for v in verdicts_since(seen))
    positions_at_rest()
    wait_until(lambda: latest_status().get('commands_accepted') == 1 and latest_status().get('sim_steps', 0) > 0,
               10.0, message='status counting the command')

    # --- refusals: unreachable, wrong frame, wrong length, NaN; nothing moves -------------------------
    here = positions_at_rest()
    # each stamped when sent: the verdicts before it may take longer than max_target_age_s in all
    bad = [(lambda: pose_array([[1.8, 0.4, 0.2], here[1]]), 'cannot reach'),
           (lambda: pose_array(here + 0.01, frame_id='world'), "frame 'world'"),
           (lambda: pose_array(here[:1]), 'holds 1 poses'),
           (lambda: pose_array([[math.nan, 0.0, 0.0], here[1]]), 'NaN')]
    for make, reason in bad:
        seen = verdicts.count()
        target_pub.publish(make())
        wait_until(lambda: verdicts_since(seen), 10.0, message=f'a verdict on a target expected to fail: {reason}')
        verdict = verdicts_since(seen)[0]
        assert not verdict['accepted'] and reason in verdict['reason'], verdict
    wait_until(lambda: latest_status().get('commands_refused') == len(bad) and
               'NaN' in latest_status().get('last_refusal', ''), 10.0, message='refusals in the task status')
    robot_process.wait_for_line(r'target refused .*cannot reach', 10.0)
    # A flood of garbage: every message refused, the log rate-limited, the node alive and still.
    logged_before = sum('target refused' in line for line in robot_process.lines)
    garbage = pose_array([[math.nan, math.inf, 0.0], here[1]])
    for _ in range(200):
        target_pub.publish(garbage)
    wait_until(lambda: latest_status().get('commands_refused', 0) >= len(bad) + 1, 10.0, message='flood refused')
    # else the flood's last NaN target supersedes the per-arm target below
    wait_until(refusals_settled, 20.0, message='the whole flood refused')
    np.testing.assert_allclose(positions(ee.last()), here, atol=1e-4)
    assert robot_process.popen.poll() is None, 'refusals must not crash the node'
    assert sum('target refused' in line for line in robot_process.lines) - logged_before < 20

    # --- a per-arm target moves that arm only -------------------------------------------------------------
    arm_target = PoseStamped()
    arm_target.header.frame_id = 'base'
    arm_target.header.stamp = node.get_clock().now().to_msg()
    arm_target.pose = pose_array([here[0] + [0.0, 0.01, -0.01]]).poses[0]
    wait_until(lambda: left_target_pub.get_subscription_count() > 0, 10.0, message='per-arm target subscriber')
    left_target_pub.publish(arm_target)
    wait_until(lambda: np.abs(positions(ee.last())[0] - (here[0] + [0.0, 0.01, -0.01])).max() < 0.003,
               MOTION_TIMEOUT_S, message='left arm reaching its own target')
    np.testing.assert_allclose(positions_at_rest()[1], here[1], atol=0.002)
    here = positions_at_rest()

    # --- pause and resume ------------------------------------------------------------------------------
    assert call_service(node, SetBool, '/fake_robot_node/set_running', SetBool.Request(data=False)).success
    wait_until(lambda: latest_status().get('running') is False, 10.0, message='status saying paused')
    paused_target = here + [0.02, 0.0, 0.0]
    target_pub.publish(pose_array(paused_target))
    count = ee.count()
    wait_until(lambda: ee.count() > count + 20, 10.0, message='ee poses while paused')
    np.testing.assert_allclose(positions(ee.last()), here, atol=1e-4)
    assert not any(joints.last().velocity), 'a paused robot reports zero joint velocities'
    assert call_service(node, SetBool, '/fake_robot_node/set_running', SetBool.Request(data=True)).success
    wait_until(lambda: np.abs(positions(ee.last()) - paused_target).max() < 0.003, MOTION_TIMEOUT_S,
               message='motion resuming after set_running true')

    # --- reset to the seeded start ---------------------------------------------------------------------
    reply = call_service(node, Trigger, '/fake_robot_node/reset', Trigger.Request(), timeout_s=60.0)
    assert reply.success, reply.message
    wait_until(lambda: np.abs(positions(ee.last()) - start).max() < 1e-4, 10.0, message='ee back at the start')
    wait_until(lambda: latest_status().get('commands_accepted') == 0, 10.0, message='status of the new episode')

    # --- parameters: out-of-range and read-only values refused; a new seed gives another start ---------
    def set_parameter(name, value):
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return call_service(node, SetParameters, '/fake_robot_node/set_parameters', request).results[0]
    refused = set_parameter('seed', -1)
    assert not refused.successful and '2147483647' in refused.reason, refused.reason
    assert not set_parameter('scene', 'gown_head').successful, 'scene is read-only'
    assert set_parameter('seed', 1).successful
    assert call_service(node, Trigger, '/fake_robot_node/reset', Trigger.Request(), timeout_s=60.0).success
    wait_until(lambda: latest_status().get('seed') == 1, 10.0, message='status of the seed-1 episode')
    assert np.abs(positions(ee.last()) - start).max() > 0.005, 'seed 1 starts elsewhere than seed 0'

    assert robot_process.stop() == 0
    assert 'Traceback' not in robot_process.output, robot_process.output


def test_fake_robot_node_delivers_every_camera_frame(processes, ros_node):
    """The scenes' frames (about a megabyte at 640 x 480) reach a best-effort subscriber in another process:
    with Fast DDS's default 512 KB shared-memory segment 3 of 200 colour frames arrived. Each frame goes with a
    CameraInfo of the same stamp, small enough to always arrive, so the count does not depend on how fast
    the robot renders on a loaded machine."""
    process = start_node(processes, 'fake_robot_node', {'scene': 'gown_head', 'camera_rate_hz': 10.0})
    node = ros_node('camera_frame_counter')
    colour = Collector(node, Image, '/camera/color/image_raw', sensor_data_qos())
    depth = Collector(node, Image, '/camera/aligned_depth_to_color/image_raw', sensor_data_qos())
    info = Collector(node, CameraInfo, '/camera/color/camera_info', sensor_data_qos())
    wait_until(lambda: info.count() >= 60, START_TIMEOUT_S, message='60 camera_info messages')
    time.sleep(0.5)   # the last frames' images after their camera_info

    def stamps(collector):
        return {Time.from_msg(m.header.stamp).nanoseconds for m in collector.matching(lambda m: True)}
    infos = sorted(stamps(info))[5:-5]     # the first and last may have passed before or after the others
    assert colour.count() and depth.count(), f'{colour.count()} colour, {depth.count()} depth, {info.count()} infos'
    assert colour.last().width * colour.last().height >= 640 * 480 and len(depth.last().data) > 512 * 1024
    for name, collector in (('colour', colour), ('depth', depth)):
        received = len(stamps(collector) & set(infos))
        assert received >= 0.9 * len(infos), f'{name}: {received} of {len(infos)} frames received'
    assert 'Fast DDS profile' in process.output
    process.kill()


def test_fake_robot_node_rejects_a_bad_parameter(processes):
    process = start_node(processes, 'fake_robot_node', {'depth_encoding': 'mono8'})
    assert process.wait(START_TIMEOUT_S) == 2
    assert 'depth_encoding' in process.output and '16UC1' in process.output


def test_shipped_config_matches_the_declared_parameters():
    from garment_insertion_ros.nodes.fake_robot_node import NODE_NAME, PARAMETERS
    from garment_insertion_ros.ros.params import check_parameters, default_params_file, read_node_parameters

    values = read_node_parameters(default_params_file(NODE_NAME), NODE_NAME)
    assert check_parameters(values, PARAMETERS) == []
    assert set(values) == {spec.name for spec in PARAMETERS}, 'every parameter has its default in the YAML'
