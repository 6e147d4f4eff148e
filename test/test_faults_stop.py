"""The stop path with real processes: fake_robot_node (PyBullet arms and cloth) and mpc_node over DDS.

A stop must reach the arm in exactly the states where it matters most, so these tests drive a gripper into
the clearance zone around the head themselves (as a faulty commander would) and then stop it: through the
robot's own /emergency_stop subscription, through the planner's e-stop service (a halt on /robot/halt that is
never guard-checked), and by killing the planner mid-motion (the robot's dead-man). Latencies are taken
from the robot's own motion status stamps, on the same clock as the moment the test asked for the stop."""
import json
import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rclpy.time import Time
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.poses import pose_array_positions, positions_to_pose_array
from garment_insertion_ros.ros.qos import best_effort_command_qos, command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, start_node

SCENE = 'gown_head'
CLEARANCE_M = 0.15 * 0.13        # config/control.yaml guard.clearance (normalised) x the gown's scale
STOP_BOUND_S = 1.0               # generous for a loaded 2-core machine; the measured figure is printed
SERVICE_STOP_BOUND_S = 2.0       # the planner's e-stop service adds a service request, which took 1.1 s in a
                                 # clean-clone run (9043218); the robot's own e-stop topic keeps STOP_BOUND_S
DEADMAN_S = 1.0                  # fake_robot_node deadman_timeout_s (its default)


@pytest.fixture
def stack(processes, ros_node):
    """fake_robot_node with slow arms and mpc_node holding (no perception runs, so it never plans) but alive:
    it serves its e-stop service and sends its heartbeat."""
    robot = start_node(processes, 'fake_robot_node', {
        'scene': SCENE, 'seed': 0, 'camera_rate_hz': 2.0, 'status_rate_hz': 5.0, 'max_tool_speed': 0.04,
        'deadman_timeout_s': DEADMAN_S})
    planner = start_node(processes, 'mpc_node', {'scenario': SCENE, 'controller': 'visual_feedback'})
    node = ros_node('stop_test')
    world = type('Stack', (), {})()
    world.robot, world.planner, world.node = robot, planner, node
    world.ee = Collector(node, PoseArray, '/ee_poses', sensor_data_qos())
    world.motion = Collector(node, String, '/robot/motion_status', latched_qos(depth=10))
    world.body = Collector(node, PointCloud2, '/sim/body_points', latched_qos())
    world.commands = Collector(node, String, '/robot/command_status', 10)
    world.targets = node.create_publisher(PoseArray, '/bimanual_target', command_qos())
    world.estop = node.create_publisher(Bool, '/emergency_stop', command_qos())
    # an e-stop driver that publishes like a sensor: a reliable-only subscription would never match it
    world.estop_best_effort = node.create_publisher(Bool, '/emergency_stop', best_effort_command_qos())
    try:
        wait_until(lambda: world.ee.count() and world.body.count() and world.motion.count(), 90,
                   message='the robot up')
    except AssertionError:
        raise AssertionError(f'ee {world.ee.count()} body {world.body.count()} motion {world.motion.count()}\n'
                             f'{robot.output[-3000:]}\n{planner.output[-2000:]}')
    status = Collector(node, String, '/sim/task_status', 10)

    def heartbeat_reaches_the_robot():
        last = status.last()
        age = json.loads(last.data).get('heartbeat_age_s') if last is not None else None
        return age is not None and age < 0.5
    wait_until(heartbeat_reaches_the_robot, 60, message="the planner's heartbeat reaching the robot")
    yield world
    for process in (planner, robot):
        process.kill()


def _grippers(world):
    return pose_array_positions(world.ee.last())


def _motion_statuses(world):
    return [json.loads(m.data) for m in world.motion.messages]


def _into_the_clearance_zone(world, depth_m):
    """A target putting the left gripper ``depth_m`` from the body's nearest point (well inside the clearance),
    the right gripper staying; published stamped now. Returns (target, nearest body point)."""
    body = pointcloud2_to_xyz(world.body.last()).astype(float)
    here = _grippers(world)
    nearest = body[np.argmin(np.linalg.norm(body - here[0], axis=1))]
    direction = (here[0] - nearest) / np.linalg.norm(here[0] - nearest)
    target = here.copy()
    target[0] = nearest + depth_m * direction
    world.targets.publish(positions_to_pose_array(target, 'base', Time(nanoseconds=time.time_ns()).to_msg()))
    return target, body


def _distance_to_body(point, body):
    return float(np.linalg.norm(body - point, axis=1).min())


def _halted_after(world, asked_ns, timeout_s=5.0):
    """The first motion status saying halted, stamped at or after ``asked_ns``; the latency in seconds."""
    def first():
        hits = [s for s in _motion_statuses(world) if s.get('halted') and s['stamp_ns'] >= asked_ns]
        return hits[0] if hits else None
    wait_until(first, timeout_s, interval_s=0.005, message='a halted motion status')
    status = first()
    return status, (status['stamp_ns'] - asked_ns) * 1e-9


def _assert_at_rest(world, seconds=0.6):
    here = _grippers(world)
    time.sleep(seconds)
    np.testing.assert_allclose(_grippers(world), here, atol=1e-5)


def test_estop_with_a_gripper_inside_the_clearance_zone_halts_the_robot(stack, capsys):
    world = stack
    target, body = _into_the_clearance_zone(world, 0.004)
    try:
        wait_until(lambda: _distance_to_body(_grippers(world)[0], body) < CLEARANCE_M, 30, interval_s=0.01,
                   message='the left gripper inside the clearance zone')
    except AssertionError:
        raise AssertionError(f'{_motion_statuses(world)} {[m.data for m in world.commands.messages]} '
                             f'{_grippers(world)} {target} {_distance_to_body(_grippers(world)[0], body)}')
    assert np.linalg.norm(_grippers(world)[0] - target[0]) > 0.003, 'still moving when the stop comes'

    # 1. The robot's own /emergency_stop subscription: no planner in the loop. Asserted by a best-effort
    # publisher (repeating it, as such a driver does), released by a reliable one.
    wait_until(lambda: world.estop_best_effort.get_subscription_count() >= 2, 10,
               message='the robot and the planner subscribed to a best-effort /emergency_stop')
    asked = time.time_ns()
    for _ in range(3):
        world.estop_best_effort.publish(Bool(data=True))
        time.sleep(0.02)
    status, latency = _halted_after(world, asked)
    assert status['estop'] and 'emergency_stop' in status['halt_reason']
    assert latency < STOP_BOUND_S
    _assert_at_rest(world)
    assert np.linalg.norm(_grippers(world)[0] - target[0]) > 0.002, 'stopped short of the target'
    world.estop.publish(Bool(data=False))
    wait_until(lambda: not _motion_statuses(world)[-1]['estop'], 5, message='e-stop released')
    _assert_at_rest(world)   # releasing it resumes nothing

    # 2. The planner's e-stop service: it sends a halt that no guard may block, from inside the zone.
    target, body = _into_the_clearance_zone(world, 0.002)
    wait_until(lambda: _motion_statuses(world)[-1]['phase'] == 'moving', 10, message='moving again')
    asked = time.time_ns()
    assert call_service(world.node, Trigger, '/mpc_node/emergency_stop', Trigger.Request()).success
    status, service_latency = _halted_after(world, asked)
    assert 'halt requested on /robot/halt' in status['halt_reason'] and not status['estop']
    assert service_latency < SERVICE_STOP_BOUND_S
    _assert_at_rest(world)
    with capsys.disabled():
        print(f'\n[stop] /emergency_stop -> robot halted: {latency * 1e3:.1f} ms; '
              f'/mpc_node/emergency_stop -> robot halted: {service_latency * 1e3:.1f} ms')


def test_planner_killed_mid_motion_halts_the_robot(stack, capsys):
    world = stack
    here = _grippers(world)
    target = here + [0.0, 0.0, 0.12]   # straight up, away from the head: 3 s at 4 cm/s
    world.targets.publish(positions_to_pose_array(target, 'base', Time(nanoseconds=time.time_ns()).to_msg()))
    wait_until(lambda: _motion_statuses(world)[-1]['phase'] == 'moving', 10, message='moving')
    time.sleep(DEADMAN_S + 0.3)   # the planner's heartbeat keeps a motion going past the dead-man timeout
    assert _motion_statuses(world)[-1]['phase'] == 'moving' and not _motion_statuses(world)[-1]['halted']

    world.planner.popen.send_signal(signal.SIGKILL)
    killed = time.time_ns()
    status, latency = _halted_after(world, killed)
    assert 'dead-man' in status['halt_reason']
    assert DEADMAN_S - 0.2 < latency < DEADMAN_S + STOP_BOUND_S
    _assert_at_rest(world)
    assert np.abs(_grippers(world) - target).max() > 0.01, 'halted short of the target'
    with capsys.disabled():
        print(f'\n[stop] planner killed -> robot halted by its dead-man after {latency * 1e3:.0f} ms '
              f'(deadman_timeout_s {DEADMAN_S})')
