"""Fault injection against the planner as a real process (mpc_node, dynamics_node over DDS), driven by a
stand-in robot and perception in the test process (node_fixtures.RigWorld). Every test records every
published target and re-checks it against the guard's rules: the count of unsafe targets must be 0."""
import json
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import (CYCLE_S, assert_all_targets_safe, call_service, pose_array, rig, start_node,  # noqa: F401
                           start_planner, untrained_checkpoint, wait_state, wait_targets)


def test_camera_stream_stopped_then_restored_holds_and_resumes(processes, rig):
    start_planner(processes, rig, perception_max_age_s=0.5)
    wait_targets(rig, 2, 60)
    status = rig.monitor.state()
    assert status['controller'] == 'visual_feedback' and status['step'] >= 2

    rig.publish_opening = False
    stopped = time.monotonic()
    status = wait_state(rig, 'holding', 10, reason_part='opening is')
    assert 'max_age 0.50 s' in status['hold_reason']
    held = time.monotonic()
    assert held - stopped < 0.5 + 2 * CYCLE_S + 1.0  # max age + a cycle, plus scheduling slack on 2 cores
    count = rig.monitor.target_count()
    time.sleep(1.0)  # observe the hold; nothing may be published during it
    assert rig.monitor.target_count() == count, 'published motion while perception was stale'

    rig.publish_opening = True
    wait_targets(rig, 2, 20)
    assert assert_all_targets_safe(rig) >= 4


def test_camera_frames_perception_keeps_refusing_end_the_episode_as_perception_lost(processes, rig, ros_node):
    # Unlike a stopped camera (above: hold, then resume), frames that come and are refused say perception
    # cannot see the opening: past evaluation.max_lost_frames the episode ends, as in the offline evaluation.
    start_planner(processes, rig, perception_max_age_s=0.5)
    wait_targets(rig, 2, 60)
    status_pub = ros_node('perception_status').create_publisher(String, '/perception_node/status', 10)
    rig.publish_opening = False
    count = rig.monitor.target_count()
    for k in range(60):
        refused = {'stamp_ns': time.time_ns(), 'reason': 'too_few_points', 'source': None,
                   'last_error': '10 opening contour points with valid depth after filtering (need 12)'}
        status_pub.publish(String(data=json.dumps(refused)))
        if rig.monitor.state().get('state') == 'done':
            break
        time.sleep(0.1)
    status = rig.monitor.state()
    assert status.get('state') == 'done' and status.get('result') == 'perception_lost', status
    assert 'too_few_points' in status['end_reason'] and 'frames in a row' in status['end_reason']
    assert rig.monitor.target_count() == count, 'published motion while perception refused every frame'
    assert assert_all_targets_safe(rig) >= 2


def test_emergency_stop_topic_and_service_halt_the_robot_and_restart_is_deliberate(processes, rig, ros_node):
    rig.speed = 0.02  # slow arms, so the stop lands mid-motion
    start_planner(processes, rig)
    client = ros_node('estop_client')
    estop_pub = client.create_publisher(Bool, '/emergency_stop', command_qos())
    wait_targets(rig, 1, 60)
    wait_until(lambda: rig.heartbeats.count() >= 3, 10, message='the planner heartbeat')
    wait_until(lambda: np.linalg.norm(rig.goal - rig.grippers) > 0.005, 10, message='arms moving')

    halts = rig.halts.count()
    estop_pub.publish(Bool(data=True))
    # The planner's part: a halt on /robot/halt within one cycle (plus transport and scheduling slack on a
    # loaded 2-core machine). How fast the stand-in arms then settle on it is the test rig's business.
    wait_until(lambda: rig.halts.count() > halts, 5, interval_s=0.005, message='a halt on /robot/halt')
    wait_until(lambda: np.linalg.norm(rig.goal - rig.grippers) < 1e-6, 5, interval_s=0.01,
               message='arms stopped by the halt')
    status = wait_state(rig, 'estopped', 5)
    assert 'emergency_stop' in status['hold_reason']
    count = rig.monitor.target_count()
    refused = call_service(client, Trigger, '/mpc_node/restart', Trigger.Request())
    assert not refused.success and 'still True' in refused.message
    time.sleep(1.0)
    assert rig.monitor.target_count() == count, 'motion published during an e-stop'

    estop_pub.publish(Bool(data=False))
    time.sleep(0.5)
    assert rig.monitor.target_count() == count, 'releasing the e-stop topic alone must not resume'
    wait_until(lambda: call_service(client, Trigger, '/mpc_node/restart', Trigger.Request()).success, 10,
               interval_s=0.2, message='restart accepted')
    wait_targets(rig, 1, 20)

    assert call_service(client, Trigger, '/mpc_node/emergency_stop', Trigger.Request()).success
    wait_state(rig, 'estopped', 5)
    count = rig.monitor.target_count()
    time.sleep(1.0)
    assert rig.monitor.target_count() == count
    assert_all_targets_safe(rig)


def test_halt_reaches_the_robot_from_inside_the_clearance_zone_and_repeats_until_confirmed(processes, rig,
                                                                                             ros_node):
    """The states where a stop matters most (a gripper too close to the body) are the ones a guard-checked
    stop-in-place could not leave: the halt is never guard-checked, and it is repeated until the robot's
    motion status says halted."""
    rig.speed = 0.02
    start_planner(processes, rig)
    client = ros_node('estop_client')
    wait_targets(rig, 1, 60)
    with rig.lock:   # a gripper pushed to within the clearance (1.5 cm) of the body's top, still moving
        top = rig.body[np.argmax(rig.body[:, 2])]
        rig.grippers[0] = top + [0.0, 0.0, 0.008]
        rig.goal = rig.grippers + [0.0, 0.0, -0.05]
    rig.follow = True
    rig.confirm_halts = False   # the robot does not confirm yet: the planner must keep sending the halt
    halts = rig.halts.count()
    assert call_service(client, Trigger, '/mpc_node/emergency_stop', Trigger.Request()).success
    wait_until(lambda: rig.halts.count() >= halts + 3, 5, interval_s=0.01, message='halts repeated each cycle')
    assert np.linalg.norm(rig.goal - rig.grippers) < 1e-6, 'the halt stopped the arms'
    rig.confirm_halts = True
    wait_until(lambda: rig.halts.count() > halts + 3, 5, interval_s=0.01, message='a halt the robot confirms')
    time.sleep(5 * CYCLE_S)
    settled = rig.halts.count()
    time.sleep(5 * CYCLE_S)
    assert rig.halts.count() == settled, 'halts keep coming after the robot reported halted'
    assert wait_state(rig, 'estopped', 5)['halts_sent'] >= 4


def test_arm_not_following_the_command_holds_and_resumes_when_it_catches_up(processes, rig):
    start_planner(processes, rig, motion_timeout_s=1.0, tracking_tolerance=0.01)
    wait_targets(rig, 1, 60)
    rig.follow = False
    wait_until(lambda: np.linalg.norm(rig.goal - rig.grippers, axis=1).max() > 0.01 or
               rig.monitor.state().get('state') == 'holding', 20, message='a command the arm does not follow')
    status = wait_state(rig, 'holding', 10, reason_part='from the last command')
    assert 'tracking_tolerance 10.0 mm' in status['hold_reason']
    count = rig.monitor.target_count()
    time.sleep(0.5)
    assert rig.monitor.target_count() == count
    rig.follow = True
    wait_targets(rig, 2, 20)
    assert_all_targets_safe(rig)


def _garbage_clouds():
    nan_points = np.full((40, 3), np.nan, np.float32)
    wrong_fields = xyz_to_pointcloud2(np.zeros((40, 3), np.float32), 'base')
    wrong_fields.fields = [PointField(name='a', offset=0, datatype=PointField.FLOAT32, count=1)]
    truncated = xyz_to_pointcloud2(np.zeros((40, 3), np.float32), 'base')
    truncated.data = truncated.data[:-7]
    far = xyz_to_pointcloud2(np.full((40, 3), 1e6, np.float32), 'base')
    wrong_frame = xyz_to_pointcloud2(np.zeros((40, 3), np.float32), 'camera_color_optical_frame')
    return [xyz_to_pointcloud2(nan_points, 'base'), xyz_to_pointcloud2(np.zeros((0, 3), np.float32), 'base'),
            wrong_fields, truncated, far, wrong_frame]


def test_garbage_clouds_and_poses_at_full_rate_neither_crash_nor_move_unsafely(processes, rig, ros_node):
    planner = start_planner(processes, rig, error_log_period_s=1.0)
    wait_targets(rig, 1, 60)
    attacker = ros_node('garbage')
    opening_pub = attacker.create_publisher(PointCloud2, '/perception/opening_points', sensor_data_qos())
    body_pub = attacker.create_publisher(PointCloud2, '/perception/body_points', latched_qos())
    ee_pub = attacker.create_publisher(PoseArray, '/ee_poses', sensor_data_qos())
    garbage = _garbage_clouds()
    bad_poses = [pose_array([[np.nan, 0, 0], [0, 0, 0]]), pose_array([[0, 0, 0]] * 3)]
    end = time.monotonic() + 4.0
    sent = 0
    while time.monotonic() < end:
        for cloud in garbage:
            opening_pub.publish(cloud)
            body_pub.publish(cloud)
        for poses in bad_poses:
            ee_pub.publish(poses)
        sent += 1
        time.sleep(0.005)
    assert planner.popen.poll() is None, f'mpc_node died under garbage input:\n{planner.output}'
    # The burst may reach the planner's keep-last queues only in part, and the log is rate-limited per
    # topic (one line per error_log_period_s = 1 s): after a quiet period longer than that, a NaN pose
    # and a wrong-frame cloud once each, so that both are certainly seen and reported.
    time.sleep(1.5)
    ee_pub.publish(bad_poses[0])
    opening_pub.publish(garbage[5])

    def rejections():
        return [line for line in planner.lines if 'rejected' in line]
    wait_until(lambda: any('NaN/inf' in line for line in rejections()) and
               any("frame 'camera" in line for line in rejections()), 10,
               message=f'NaN/inf and wrong-frame clouds reported (rejections so far: {rejections()[-5:]})')
    # rate-limited: about one line per kind per error_log_period_s, not one per message (sent ~ x1000)
    assert len(rejections()) < 40, f'{len(rejections())} log lines for {sent} rounds of garbage'
    assert planner.popen.poll() is None, f'mpc_node died under garbage input:\n{planner.output}'
    # A far-away body cloud (finite, so not rejected as malformed) makes it hold: a body far from the
    # expected place is never planned around. Sent once more on its own, because in the burst above the
    # subscriber's queue may have kept only the malformed clouds that followed it.
    rig.publish_body = False   # the far cloud is the newest body cloud, not replaced by the rig's next one
    body_pub.publish(garbage[4])
    wait_state(rig, 'holding', 10, reason_part='from the expected body axis')
    # Perception re-captures the body; the planner goes on.
    rig.publish_body = True
    wait_targets(rig, 1, 30)
    assert_all_targets_safe(rig)


def test_dynamics_node_killed_mid_episode_holds_within_a_cycle_and_resumes_with_a_new_one(processes, rig,
                                                                                            tmp_path):
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    dynamics = start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint)})
    start_planner(processes, rig, controller='mpc', dynamics='remote', dynamics_timeout_s=1.0)
    wait_targets(rig, 2, 90)
    assert rig.monitor.state()['controller'] == 'mpc'

    dynamics.kill()
    killed = time.monotonic()
    status = wait_state(rig, 'holding', 15, reason_part='dynamics')
    # one cycle: the request in flight times out (dynamics_timeout_s) and the planner says so
    assert time.monotonic() - killed < 1.0 + 2 * CYCLE_S + 3.0, status
    count = rig.monitor.target_count()
    time.sleep(1.5)
    assert rig.monitor.target_count() == count, 'published motion without a dynamics model'

    start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint)})
    wait_targets(rig, 2, 60)
    assert_all_targets_safe(rig)


def test_parameters_out_of_range_are_refused_with_the_allowed_range(processes, rig, ros_node):
    start_planner(processes, rig)
    client = ros_node('param_client')

    def set_parameter(name, value):
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return call_service(client, SetParameters, '/mpc_node/set_parameters', request, timeout_s=60).results[0]
    refused = set_parameter('perception_max_age_s', 100.0)
    assert not refused.successful and '60' in refused.reason and '0.05' in refused.reason
    wrong_choice = set_parameter('observation_source', 'guess')
    assert not wrong_choice.successful and 'perception, ground_truth' in wrong_choice.reason
    assert set_parameter('perception_max_age_s', 0.8).successful
