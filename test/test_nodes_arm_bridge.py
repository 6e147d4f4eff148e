"""arm_bridge_node driving fake_robot_node through the arms' joint-trajectory controller topics, as real
processes over DDS. The fake robot plays the hardware: its own target topics are off (cartesian_targets
false), and its stop inputs, motion status, command status and tool poses are remapped under /fake_robot, so
only the bridge commands and stops it and only the bridge reports to the planner. Latencies come from the
stamps of the robot's own joint states and of the bridge's motion status, on the clock the test asked on."""
import json
import math
import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header, String
from trajectory_msgs.msg import JointTrajectory

from garment_insertion_ros.nodes.dynamics_parameters import SHIPPED_CHECKPOINT
from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor, unsafe_targets
from garment_insertion_ros.control.task_parameters import scenario_task
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.motion_parameters import MOTION_PARAMETERS, STOP_PARAMETERS
from garment_insertion_ros.ros.params import check_parameters, default_params_file, read_node_parameters
from garment_insertion_ros.ros.poses import pose_array_positions, positions_to_pose_array
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, guard_limits_for, start_node

MAX_TRAVEL_M = 2.0          # both: an unreachable target is the IK's to refuse
TOOL_SPEED = 0.04           # m/s, both: slow enough to stop mid-motion
HARDWARE_REMAPS = {topic: '/fake_robot' + topic for topic in (
    '/emergency_stop', '/robot/halt', '/robot/heartbeat', '/robot/command_status', '/robot/motion_status',
    '/ee_poses', '/left_arm/ee_pose', '/right_arm/ee_pose')}


def _hardware(processes, scene='scarf_head', **parameters):
    """fake_robot_node as the arms' hardware: joint trajectories in, joint states out, no rules of its own
    that could stop the arm in the bridge's place (dead-man 60 s)."""
    return start_node(processes, 'fake_robot_node', dict(
        {'scene': scene, 'seed': 0, 'cartesian_targets': False, 'camera_rate_hz': 2.0, 'status_rate_hz': 5.0,
         'max_travel': MAX_TRAVEL_M, 'max_tool_speed': TOOL_SPEED, 'deadman_timeout_s': 60.0}, **parameters),
        remaps=HARDWARE_REMAPS)


def _bridge(processes, **parameters):
    # A target age limit and a dead-man well above DDS's delivery delays on a loaded machine (a reliable sample
    # repaired after a loss has come 1-3 s late), so that a target is refused for its own reason and a motion
    # is halted only when a test stops the heartbeat; the age refusal is tested with a target older than that,
    # the dead-man with a shorter timeout. Joint states, too, have come 0.54-0.85 s apart in clean-clone runs:
    # stale ones are tested by killing the robot.
    return start_node(processes, 'arm_bridge_node', dict(
        {'max_travel': MAX_TRAVEL_M, 'max_tool_speed': TOOL_SPEED, 'log_period_s': 0.5, 'max_target_age_s': 10.0,
         'deadman_timeout_s': 10.0, 'joint_state_timeout_s': 2.0}, **parameters))


class World:
    def __init__(self, node):
        self.node = node
        self.joints = Collector(node, JointState, '/joint_states', sensor_data_qos(depth=50))
        self.ee = Collector(node, PoseArray, '/ee_poses', sensor_data_qos(depth=50))
        self.hardware_ee = Collector(node, PoseArray, '/fake_robot/ee_poses', sensor_data_qos(depth=50))
        self.motion = Collector(node, String, '/robot/motion_status', latched_qos(depth=10))
        self.verdicts = Collector(node, String, '/robot/command_status', 100)
        self.hardware_verdicts = Collector(node, String, '/fake_robot/robot/command_status', 100)
        self.trajectories = {arm: Collector(node, JointTrajectory, f'/{arm}_arm_controller/joint_trajectory',
                                            command_qos(depth=100)) for arm in ('left', 'right')}
        self.targets = node.create_publisher(PoseArray, '/bimanual_target', command_qos())
        self.estop = node.create_publisher(Bool, '/emergency_stop', command_qos())
        self.halt = node.create_publisher(String, '/robot/halt', command_qos())
        self.heartbeat = node.create_publisher(Header, '/robot/heartbeat', command_qos())
        self.beating = True
        node.create_timer(0.1, lambda: self.beating and self.heartbeat.publish(
            Header(stamp=node.get_clock().now().to_msg())))

    def wait_up(self, processes, timeout_s=90):
        try:
            wait_until(lambda: self.ee.count() and self.hardware_ee.count() and self.motion.count()
                       and self.targets.get_subscription_count(), timeout_s, message='bridge and robot up')
        except AssertionError:
            raise AssertionError('\n'.join(p.output[-3000:] for p in processes))

    def grippers(self):
        return pose_array_positions(self.ee.last())

    def statuses(self):
        return [json.loads(m.data) for m in self.motion.messages]

    def verdicts_since(self, count):
        return [json.loads(m.data) for m in self.verdicts.messages[count:]]

    def send(self, positions, frame_id='base', stamp_ns='now'):
        stamp_ns = time.time_ns() if stamp_ns == 'now' else stamp_ns
        msg = positions_to_pose_array(positions, frame_id, Time(nanoseconds=stamp_ns).to_msg())
        seen = self.verdicts.count()
        self.targets.publish(msg)
        wait_until(lambda: self.verdicts_since(seen), 20, message=f'a verdict on {positions}')
        return self.verdicts_since(seen)[0], stamp_ns

    def at_rest(self, command_stamp_ns=None, timeout_s=30):
        """The tool poses once the bridge reports settled (after the command stamped ``command_stamp_ns``)."""
        def settled():
            status = self.statuses()[-1]
            return status['settled'] and command_stamp_ns in (None, status['last_command_stamp_ns'])
        wait_until(settled, timeout_s, message='the bridge reporting settled')
        stamp_ns = self.statuses()[-1]['stamp_ns']
        wait_until(lambda: time_msg_to_ns(self.ee.last().header.stamp) >= stamp_ns, 5, message='poses at rest')
        return self.grippers()


@pytest.fixture
def world(ros_node):
    return World(ros_node('arm_bridge_test'))


def test_targets_move_the_robot_through_its_controllers_and_bad_ones_are_refused(processes, world):
    hardware, bridge = _hardware(processes), _bridge(processes)
    world.wait_up([hardware, bridge])
    node = world.node
    assert node.count_subscribers('/bimanual_target') == 1, 'only the bridge takes targets'
    assert node.count_publishers('/robot/motion_status') == 1, 'only the bridge reports to the planner'
    # The bridge's tool poses are FK of the joints the robot measured: the robot's own poses, stamp for stamp.
    # (both streams are best effort: on a loaded machine some poses of either never arrive here)
    def common_stamps():
        return set(time_msg_to_ns(m.header.stamp) for m in world.ee.messages) & \
            set(time_msg_to_ns(m.header.stamp) for m in world.hardware_ee.messages)
    wait_until(lambda: len(common_stamps()) >= 5, 20, message='poses of the same joint states from both')
    ours = {time_msg_to_ns(m.header.stamp): pose_array_positions(m) for m in world.ee.messages}
    theirs = {time_msg_to_ns(m.header.stamp): pose_array_positions(m) for m in world.hardware_ee.messages}
    common = sorted(set(ours) & set(theirs))
    for stamp in common:
        np.testing.assert_allclose(ours[stamp], theirs[stamp], atol=1e-9)

    # --- an accepted target: one trajectory per controller, the robot's tools on the target ------------------
    start = world.at_rest()
    target = start + [[0.0, 0.0, -0.03], [0.0, 0.0, -0.03]]
    verdict, stamp_ns = world.send(target)
    assert verdict['accepted'] and verdict['stamp_ns'] == stamp_ns, verdict
    wait_until(lambda: all(c.count() for c in world.trajectories.values()), 10, message='trajectories')
    for arm, collector in world.trajectories.items():
        msg = collector.last()
        assert msg.joint_names == [f'{arm}_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]
        assert time_msg_to_ns(msg.header.stamp) == 0 and len(msg.points) >= 3
        assert all(len(p.positions) == 7 and len(p.velocities) == 7 for p in msg.points)
        assert math.isclose(msg.points[-1].time_from_start.sec + msg.points[-1].time_from_start.nanosec * 1e-9,
                            verdict['duration_s'], abs_tol=1e-3)
    here = world.at_rest(stamp_ns)
    np.testing.assert_allclose(here, target, atol=0.003)
    status = world.statuses()[-1]
    assert status['last_command_stamp_ns'] == stamp_ns and status['commands_accepted'] == 1
    phases = [s['phase'] for s in world.statuses()]
    assert 'moving' in phases and phases.index('moving') < len(phases) - 1 - phases[::-1].index('settling')
    hardware_verdicts = [json.loads(m.data) for m in world.hardware_verdicts.messages]
    assert len(hardware_verdicts) == 2 and all(v['accepted'] and v['reason'] == '' for v in hardware_verdicts), \
        'the robot ran both trajectories as sent, not slowed down'

    # --- refusals: the fake robot's words, nothing sent to the controllers, nothing moves ------------------------
    sent = [c.count() for c in world.trajectories.values()]
    bad = [(dict(positions=[[1.8, 0.4, 0.2], here[1]]), 'left arm cannot reach'),
           (dict(positions=here + [0.0, MAX_TRAVEL_M + 0.1, 0.0]), 'more than max_travel_m'),
           (dict(positions=[[math.nan, 0.0, 0.0], here[1]]), 'target position contains NaN or inf'),
           (dict(positions=here + 0.01, frame_id='world'),
            "/bimanual_target is in frame 'world', expected 'base'"),
           (dict(positions=here[:1]), '/bimanual_target holds 1 poses, expected 2 [left, right]'),
           (dict(positions=here + 0.01, stamp_ns=time.time_ns() - 30 * 10 ** 9), 's old (max_target_age_s 10 s)'),
           (dict(positions=here + 0.01, stamp_ns=0), 'target is not stamped')]
    for arguments, reason in bad:
        verdict, _ = world.send(**arguments)
        assert not verdict['accepted'] and reason in verdict['reason'], (reason, verdict)
    time.sleep(0.5)
    assert [c.count() for c in world.trajectories.values()] == sent, 'a refused target reached a controller'
    np.testing.assert_allclose(world.grippers(), here, atol=1e-6)
    bridge.wait_for_line(r'target refused .*cannot reach', 10.0)

    # --- joint states gone (the robot died): targets refused, the arms no longer count as at rest --------------
    hardware.popen.send_signal(signal.SIGKILL)
    hardware.wait(10)
    wait_until(lambda: world.statuses()[-1]['joint_states'] != 'ok', 10, message='stale joint states reported')
    assert world.statuses()[-1]['phase'] == 'moving' and not world.statuses()[-1]['settled']
    verdict, _ = world.send(here + [0.0, 0.0, -0.01])
    assert not verdict['accepted'] and 'robot not ready: joint_states are' in verdict['reason'], verdict
    assert bridge.stop() == 0
    assert 'Traceback' not in bridge.output, bridge.output


def _first(items, predicate):
    return next((item for item in items if predicate(item)), None)


def _stop_latencies(world, asked_ns, moving_velocity):
    """(s from asking to the bridge's halted status, to the first robot joint state no longer following the
    motion, to the first at rest) from the stamps; the robot's at-rest joint state once it came."""
    def measured():
        halted = _first(world.statuses(), lambda s: s['halted'] and s['stamp_ns'] >= asked_ns)
        states = [m for m in list(world.joints.messages) if time_msg_to_ns(m.header.stamp) >= asked_ns]
        left = _first(states, lambda m: float(np.dot(m.velocity, moving_velocity)) <= 0.0)
        rest = _first(states, lambda m: not any(m.velocity))
        return (halted, left, rest) if halted and left and rest else None
    wait_until(measured, 15, interval_s=0.01, message='the bridge halted and the robot at rest')
    halted, left, rest = measured()
    return ((halted['stamp_ns'] - asked_ns) * 1e-9, (time_msg_to_ns(left.header.stamp) - asked_ns) * 1e-9,
            (time_msg_to_ns(rest.header.stamp) - asked_ns) * 1e-9), halted


def _robot_at_rest_since(world, asked_ns):
    """The first joint state of the robot at rest stamped after ``asked_ns`` (needs no bridge running)."""
    def rest():
        states = [m for m in list(world.joints.messages) if time_msg_to_ns(m.header.stamp) >= asked_ns]
        return _first(states, lambda m: not any(m.velocity))
    wait_until(rest, 5, interval_s=0.01, message='the robot at rest')
    return rest()


def _move_up(world, metres):
    """A long motion (metres / 4 cm/s) up, away from the body; returns (target, the joint velocity mid-way)."""
    target = world.at_rest() + [0.0, 0.0, metres]
    for _ in range(3):   # a loaded machine may hold back the robot's joint states past the bridge's timeout:
        verdict, _ = world.send(target)   # the bridge then refuses, as it must; the test is about what follows
        if verdict['accepted'] or not verdict['reason'].startswith('robot not ready'):
            break
        time.sleep(1.0)
    assert verdict['accepted'], verdict
    wait_until(lambda: any(world.joints.last().velocity), 10, interval_s=0.01, message='the robot moving')
    time.sleep(0.3)
    return target, np.array(world.joints.last().velocity)


def _assert_still(world, seconds=0.6):
    """The robot's joints do not move, nor the bridge's tool poses once they caught up with them (the bridge
    may be a few joint states behind on a loaded machine)."""
    joints = world.joints.last()
    wait_until(lambda: time_msg_to_ns(world.ee.last().header.stamp) >= time_msg_to_ns(joints.header.stamp), 5,
               message="the bridge's tool poses catching up with the joint states")
    here = world.grippers()
    time.sleep(seconds)
    np.testing.assert_array_equal(world.joints.last().position, joints.position)
    assert not any(world.joints.last().velocity)
    np.testing.assert_allclose(world.grippers(), here, atol=1e-9)


@pytest.mark.parametrize('stop_message', ['hold_point', 'empty'])
def test_estop_halt_and_dead_man_through_the_bridge_stop_the_robot_mid_motion(processes, world, capsys,
                                                                               stop_message):
    # The e-stop, the halt and the bridge's own Ctrl-C with the 10 s dead-man (a heartbeat delivered late must
    # not halt the arm first), the dead-man with 1 s on a bridge of its own.
    hardware, bridge = _hardware(processes), _bridge(processes, stop_message=stop_message)
    world.wait_up([hardware, bridge])
    figures = []

    # 1. e-stop: the bridge stops both controllers, refuses targets while asserted, resumes nothing. A 5 s
    # motion: in a clean-clone run the e-stop took effect 2.6 s into a 3 s one (late DDS samples, above).
    target, velocity = _move_up(world, 0.2)
    asked = time.time_ns()
    world.estop.publish(Bool(data=True))
    latencies, halted = _stop_latencies(world, asked, velocity)
    assert halted['estop'] and 'emergency_stop' in halted['halt_reason'], halted
    figures.append(('emergency_stop', latencies))
    _assert_still(world)
    assert np.abs(world.grippers() - target).max() > 0.02, f'went on to the target; latencies (s) {latencies}'
    verdict, _ = world.send(world.grippers() + [0.0, 0.0, 0.01])
    assert not verdict['accepted'] and 'e-stop asserted' in verdict['reason']
    world.estop.publish(Bool(data=False))
    wait_until(lambda: not world.statuses()[-1]['estop'], 5, message='e-stop released')
    _assert_still(world)

    # 2. halt on robot/halt (as mpc_node sends it), then a new target is followed again.
    target, velocity = _move_up(world, 0.1)
    asked = time.time_ns()
    world.halt.publish(String(data='test'))
    latencies, halted = _stop_latencies(world, asked, velocity)
    assert halted['halt_reason'] == 'halt requested on /robot/halt: test' and not halted['estop'], halted
    figures.append(('robot/halt', latencies))
    _assert_still(world)

    # 3. Ctrl-C of the bridge mid-motion: it stops the arms before it exits, nothing runs on unsupervised.
    target, velocity = _move_up(world, 0.1)
    asked = time.time_ns()
    assert bridge.stop() == 0, bridge.output[-2000:]
    assert 'arm bridge shutting down: both arms stopped' in bridge.output
    rest = _robot_at_rest_since(world, asked)
    figures.append(('Ctrl-C of the bridge', (None, None, (time_msg_to_ns(rest.header.stamp) - asked) * 1e-9)))
    held = np.array(world.joints.last().position)
    time.sleep(0.6)
    np.testing.assert_array_equal(world.joints.last().position, held)
    assert np.abs(pose_array_positions(world.hardware_ee.last()) - target).max() > 0.02, 'went on to the target'

    # 4. dead-man: the heartbeat stops mid-motion.
    restarted = time.time_ns()
    bridge = _bridge(processes, stop_message=stop_message, deadman_timeout_s=1.0)
    wait_until(lambda: world.statuses()[-1]['stamp_ns'] > restarted and world.targets.get_subscription_count(),
               60, message='the bridge with a 1 s dead-man up')
    target, velocity = _move_up(world, 0.1)
    world.beating = False
    silent = time.time_ns()
    latencies, halted = _stop_latencies(world, silent, velocity)
    assert 'dead-man' in halted['halt_reason'], halted
    assert 0.8 < latencies[0] < 2.0, latencies   # deadman_timeout_s 1.0 after the last heartbeat
    figures.append(('dead-man', latencies))
    _assert_still(world)
    assert np.abs(world.grippers() - target).max() > 0.01
    hardware_sources = {json.loads(m.data)['source'] for m in world.hardware_verdicts.messages}
    assert hardware_sources == {'left_arm_controller/joint_trajectory', 'right_arm_controller/joint_trajectory'}
    with capsys.disabled():
        for name, (halted_s, stopped_s, rest_s) in figures:
            steps = '' if halted_s is None else (f'bridge halted {halted_s * 1e3:.1f} ms, robot off its trajectory '
                                                 f'{stopped_s * 1e3:.1f} ms, ')
            print(f'\n[arm bridge, stop_message {stop_message}] {name} -> {steps}at rest {rest_s * 1e3:.1f} ms')


def test_a_planner_episode_in_lock_step_through_the_bridge(processes, world, capsys):
    """mpc_node (the MPC on the simulator's ground truth) plans against the bridge's motion status exactly as
    against the fake robot's; every target it publishes is accepted, executed and guard-safe."""
    scenario = 'jacket_hand'
    hardware = _hardware(processes, scene=scenario, camera_rate_hz=10.0, max_travel=0.5, max_tool_speed=0.1)
    monitor = EpisodeMonitor(world.node, body_topic='/sim/body_points', body_latched=False)
    world.beating = False   # the planner sends its own heartbeat
    bridge_status = Collector(world.node, String, '/arm_bridge_node/status', 10)
    bridge = _bridge(processes, max_travel=0.5, max_tool_speed=0.1)
    wait_until(lambda: monitor.grippers is not None and monitor.body is not None, 90,
               message="the bridge's tool poses and the body at the monitor")
    planner = start_node(processes, 'mpc_node', {'scenario': scenario, 'controller': 'mpc', 'dynamics': 'remote',
                                                 'n_candidates': 128, 'observation_source': 'ground_truth',
                                                 'arrival_tolerance': 0.005})
    # The planner cannot decide before the dynamics_node answers: the monitor sees it before its first target,
    # and records and re-checks every one.
    wait_until(lambda: monitor.state() and world.node.count_publishers('/bimanual_target') >= 1, 90,
               message='the planner, seen by the monitor')
    dynamics = start_node(processes, 'dynamics_node', {'checkpoint': str(SHIPPED_CHECKPOINT)})
    world.wait_up([hardware, bridge, planner, dynamics])
    started = time.monotonic()
    ended = wait_until(lambda: monitor.state().get('state') == 'done', 120, interval_s=0.2,
                       message=f'the end of the episode (planner {monitor.state()})')
    assert ended
    seconds = time.monotonic() - started
    state = monitor.state()
    targets = monitor.targets_since(0.0)
    # Counted by the nodes themselves (a reply published before this test's subscriber matched is not lost there).
    assert targets and state['published'] == len(targets) and state['robot_refusals'] == 0
    assert world.statuses()[-1]['commands_accepted'] == len(targets)
    wait_until(lambda: bridge_status.count() and json.loads(bridge_status.last().data)['commands_accepted'] ==
               len(targets), 5, message="the bridge's own status")
    assert json.loads(bridge_status.last().data)['commands_refused'] == 0
    wait_until(lambda: monitor.sim().get('arm_trajectories_accepted') == 2 * len(targets), 5,
               message="the robot's status counting every trajectory")
    assert monitor.sim()['arm_trajectories_refused'] == 0
    slowed = [json.loads(m.data) for m in world.hardware_verdicts.messages if json.loads(m.data)['reason']]
    assert not slowed, f'every trajectory run as sent (planned from the arms at rest, never slowed down): {slowed}'
    limits = guard_limits_for(scenario_task(scenario).scale, scenario)
    assert unsafe_targets(targets, limits, slack=0.005 + 1e-4) == []
    sim = monitor.sim()
    assert planner.stop() == 0 and 'Traceback' not in bridge.output
    with capsys.disabled():
        print(f"\n[arm bridge] {scenario} MPC episode through the bridge: {state.get('result')} after "
              f"{len(targets)} targets in {seconds:.1f} s (simulator success {sim.get('success')}, "
              f"failure {sim.get('failure')})")


def test_shipped_config_sets_every_parameter_and_the_fake_robots_limits():
    from garment_insertion_ros.nodes.arm_bridge_node import NODE_NAME, PARAMETERS
    values = read_node_parameters(default_params_file(NODE_NAME), NODE_NAME)
    assert check_parameters(values, PARAMETERS) == []
    assert set(values) == {spec.name for spec in PARAMETERS}, 'every parameter has its default in the YAML'
    robot = read_node_parameters(default_params_file('fake_robot_node'), 'fake_robot_node')
    for spec in MOTION_PARAMETERS + STOP_PARAMETERS:   # the same limits: the same targets refused
        assert values[spec.name] == robot[spec.name] == spec.default, spec.name


def test_a_bad_parameter_ends_the_bridge_with_the_reason(processes):
    process = start_node(processes, 'arm_bridge_node', {'stop_message': 'brake'})
    assert process.wait(60) == 2
    assert 'stop_message' in process.output and 'hold_point' in process.output, process.output
