"""The bridge to a real arm's controllers, without ROS: the same planning and refusals as the fake robot, its
joint trajectories executed by the fake robot's own joint-trajectory input, the stop path and the phases.

The bridge runs on a hand-driven clock (no timing in these tests); the fake robot is the real one (PyBullet
arms and cloth) on the scarf scene."""
import math
import time

import numpy as np
import pytest

from garment_insertion_ros.robot.arm_bridge import ArmBridge, ArmBridgeConfig, MeasuredJoints
from garment_insertion_ros.robot.command_planning import MotionConfig, message_refusal
from garment_insertion_ros.robot.fake_robot import FakeRobot, FakeRobotConfig
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.joint_commands import ArmCommand, ArmsTrajectory, arm_points
from garment_insertion_ros.robot.runner import RobotRunner
from garment_insertion_ros.robot.sim_adapter import open_scene
from garment_insertion_ros.robot.stop import ESTOP_REFUSAL, StopConfig
from garment_insertion_ros.robot.trajectory import JointTrajectory
from helpers.polling import wait_until

MAX_TRAVEL_M = 2.0   # both robots: far enough for an unreachable target to be refused by the IK


@pytest.fixture(scope='module')
def scarf_robot():
    env, scene, task_monitor = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(max_travel_m=MAX_TRAVEL_M),
                      task_monitor_factory=task_monitor)
    yield robot
    robot.close()


@pytest.fixture
def robot(scarf_robot):
    assert scarf_robot.reset(0).accepted
    return scarf_robot


class Clock:
    def __init__(self):
        self.now = time.time_ns()

    def __call__(self):
        return self.now

    def advance(self, seconds):
        self.now += int(round(seconds * 1e9))


class Rig:
    """A bridge on a hand-driven clock whose sent commands are recorded."""

    def __init__(self, config=None):
        config = config or ArmBridgeConfig(motion=MotionConfig(max_travel_m=MAX_TRAVEL_M))
        self.clock = Clock()
        self.sent = []
        self.bridge = ArmBridge(self.sent.append, config, clock_ns=self.clock)

    def measure(self, robot):
        self.bridge.joint_state(robot.joint_names, robot.joints, robot.joint_velocities(), self.clock.now)

    def command(self, robot, positions, stamp_ns='now'):
        self.measure(robot)
        return self.bridge.command(positions, None, self.clock.now if stamp_ns == 'now' else stamp_ns)

    def run_on(self, robot, commands=None):
        """The fake robot executes the commands the bridge sent last (each arm its own)."""
        for arm, command in (commands or self.sent[-1]).items():
            outcome = robot.follow_arm_trajectory(arm, command)
            assert outcome.accepted and outcome.reason == '', outcome

    def tick(self, robot, seconds=0.02):
        """Robot and bridge one control period on: the robot moves, the bridge measures and ticks."""
        robot.tick()
        self.clock.advance(seconds)
        self.measure(robot)
        return self.bridge.tick()


@pytest.fixture
def rig():
    made = Rig()
    yield made
    made.bridge.close()


def run_until_still(robot, max_ticks=3000):
    for _ in range(max_ticks):
        robot.tick()
        if not robot.moving:
            return
    raise AssertionError('robot still moving after the tick budget')


# ---- one planning, one set of refusals ---------------------------------------------------------------

class Listener:
    def __init__(self):
        self.commands = []

    def on_command(self, outcome, source, tag):
        self.commands.append(outcome)

    def on_state(self, state):
        pass

    on_camera = on_status = on_error = lambda self, *args: None


BAD_TARGETS = {
    'unreachable': lambda here: [[1.8, 0.4, 0.2], None],
    'too far': lambda here: [here[0] + [0.0, MAX_TRAVEL_M + 0.1, 0.0], here[1]],
    'NaN': lambda here: [[math.nan, 0.0, 0.0], here[1]],
    'wrong length': lambda here: [here[0]],
}


@pytest.mark.parametrize('kind', sorted(BAD_TARGETS))
def test_the_bridge_refuses_a_bad_target_with_the_fake_robots_words(robot, rig, kind):
    here = robot.tool_positions()
    target = BAD_TARGETS[kind](here)
    expected = robot.command(target)
    outcome = rig.command(robot, target)
    assert not expected.accepted and not outcome.accepted
    assert outcome.reason == expected.reason, (outcome.reason, expected.reason)
    assert rig.sent == [] and rig.bridge.commands_refused == 1 and rig.bridge.last_refusal == expected.reason
    assert {'unreachable': 'cannot reach', 'too far': 'max_travel_m', 'NaN': 'NaN',
            'wrong length': 'expected 2'}[kind] in outcome.reason


@pytest.mark.parametrize('stamp', ['unstamped', '5 s old', '60 s ahead'])
def test_stale_targets_are_refused_as_the_fake_robots_runner_refuses_them(robot, rig, stamp):
    listener = Listener()
    runner = RobotRunner(robot, listener, stop_config=StopConfig(), clock_ns=rig.clock)
    offsets_s = {'unstamped': None, '5 s old': -5, '60 s ahead': 60}
    stamp_ns = 0 if offsets_s[stamp] is None else rig.clock.now + offsets_s[stamp] * 10 ** 9
    target = list(robot.tool_positions() + [0.0, 0.0, -0.01])
    runner.start()
    try:
        runner.submit_target(target, stamp_ns=stamp_ns)
        wait_until(lambda: listener.commands, 10.0, message='the runner answering')
    finally:
        runner.stop()
    outcome = rig.command(robot, target, stamp_ns=stamp_ns)
    assert not outcome.accepted and outcome.reason == listener.commands[0].reason
    assert rig.sent == []


def test_message_level_refusals_are_the_same_function_for_both_nodes():
    assert "frame 'world'" in message_refusal('world', 'base', '/bimanual_target', 2)
    assert 'holds 1 poses' in message_refusal('base', 'base', '/bimanual_target', 1)
    assert message_refusal('base', 'base', '/bimanual_target', 2) is None
    assert message_refusal('base', 'base', '/left_arm/target_pose') is None


def test_missing_or_stale_joint_states_refuse_every_target(robot, rig):
    target = list(robot.tool_positions() + [0.0, 0.0, -0.01])
    outcome = rig.bridge.command(target, None, rig.clock.now)
    assert not outcome.accepted and 'robot not ready: no joint_states received for left_s0' in outcome.reason
    rig.measure(robot)
    rig.clock.advance(0.6)
    outcome = rig.bridge.command(target, None, rig.clock.now)
    assert not outcome.accepted and 'joint_states are 0.60 s old' in outcome.reason
    # one arm's joints fresh, the other's stale: still refused
    rig.bridge.joint_state(robot.joint_names[:7], robot.joints[:7], (), rig.clock.now)
    assert 'old' in rig.bridge.command(target, None, rig.clock.now).reason
    assert rig.sent == []
    assert rig.command(robot, target).accepted


# ---- accepted targets: what goes to the controllers, and the fake robot running it ------------------------

def test_an_accepted_target_becomes_one_limited_trajectory_per_arm_that_the_fake_robot_follows(robot, rig):
    start = robot.tool_positions()
    target = start + [[0.02, 0.0, -0.04], [0.02, 0.0, -0.04]]
    outcome = rig.command(robot, list(target))
    assert outcome.accepted, outcome.reason
    (commands,) = rig.sent
    limits = robot.kinematics.limits
    for arm, command in commands.items():
        part = robot.kinematics.arm_slice(arm)
        assert list(command.joint_names) == robot.joint_names[part]
        times, positions, velocities = (np.array(v) for v in (command.times_s, command.positions, command.velocities))
        assert times[0] > 0 and np.all(np.diff(times) > 0)
        assert math.isclose(times[-1], outcome.details['duration_s'], abs_tol=1e-8)
        assert np.all(positions >= limits.lower[part]) and np.all(positions <= limits.upper[part])
        steps = np.abs(np.diff(np.vstack([robot.joints[part], positions]), axis=0))
        assert np.all(steps <= limits.velocity[part] * 0.3 * np.diff(np.concatenate([[0], times]))[:, None] + 1e-9)
        assert np.all(np.abs(velocities) <= limits.velocity[part] * 0.3 + 1e-9)
        np.testing.assert_array_equal(velocities[-1], 0.0)
    assert commands['left'].times_s == commands['right'].times_s, 'both arms timed alike: one bimanual motion'
    rig.run_on(robot)
    run_until_still(robot)
    np.testing.assert_allclose(robot.tool_positions(), target, atol=robot.config.ik_position_tolerance_m)
    assert robot.arm_trajectories_accepted == 2 and robot.task_status()['arm_trajectories_accepted'] == 2


def test_a_per_arm_target_keeps_the_other_arm(robot, rig):
    right = robot.tool_positions()[1]
    left_target = robot.tool_positions()[0] + [0.0, 0.02, -0.02]
    assert rig.command(robot, [left_target, None]).accepted
    rig.run_on(robot)
    run_until_still(robot)
    np.testing.assert_allclose(robot.tool_positions()[0], left_target, atol=robot.config.ik_position_tolerance_m)
    np.testing.assert_allclose(robot.tool_positions()[1], right, atol=robot.config.ik_position_tolerance_m)


# ---- the fake robot's joint-trajectory input ------------------------------------------------------------

def _left(robot, points, times, names=None):
    names = names or robot.joint_names[:7]
    return ArmCommand(tuple(names), tuple(times), tuple(tuple(p) for p in points))


def test_a_too_fast_trajectory_is_slowed_down_to_the_velocity_limits(robot):
    goal = robot.joints[:7] + 0.3
    outcome = robot.follow_arm_trajectory('left', _left(robot, [goal], [0.05]))
    assert outcome.accepted and 'slowed down' in outcome.reason
    speed = robot.kinematics.limits.velocity[:7] * robot.config.speed_scale
    assert math.isclose(outcome.details['duration_s'], float(np.max(0.3 / speed)), rel_tol=1e-9)
    joints = [robot.joints]
    while robot.moving:
        robot.tick()
        joints.append(robot.joints)
    rates = np.abs(np.diff(joints, axis=0)) / robot.config.control_period_s
    assert np.all(rates <= np.concatenate([speed, speed]) + 1e-9)
    np.testing.assert_allclose(robot.joints[:7], goal, atol=1e-12)


@pytest.mark.parametrize('change, reason', [
    (lambda r, c: _left(r, c.positions, c.times_s, names=r.joint_names[7:]), "are not the left arm's joints"),
    (lambda r, c: _left(r, [p[:6] for p in c.positions], c.times_s), 'has 6 positions for 7 joints'),
    (lambda r, c: _left(r, [c.positions[0], [math.nan] * 7], c.times_s), 'NaN'),
    (lambda r, c: _left(r, c.positions, c.times_s[::-1]), 'strictly increasing'),
    (lambda r, c: _left(r, [c.positions[0], np.asarray(c.positions[1]) + [0, 0, 0, 9.0, 0, 0, 0]], c.times_s),
     'left_e1 at point 1'),
])
def test_a_bad_joint_trajectory_is_refused_and_nothing_moves(robot, change, reason):
    here = robot.joints
    good = _left(robot, [here[:7] + 0.01, here[:7] + 0.02], [0.5, 1.0])
    outcome = robot.follow_arm_trajectory('left', change(robot, good))
    assert not outcome.accepted and reason in outcome.reason, outcome.reason
    assert robot.arm_trajectories_refused == 1 and robot.last_refusal == outcome.reason
    for _ in range(10):
        robot.tick()
    np.testing.assert_array_equal(robot.joints, here)


def test_each_arm_follows_its_own_controller_and_an_empty_trajectory_stops_one_arm(robot):
    here = robot.joints
    left_goal, right_goal = here[:7] + 0.05, here[7:] - 0.05
    assert robot.follow_arm_trajectory('left', _left(robot, [left_goal], [1.0])).accepted
    for _ in range(10):
        robot.tick()
    right = ArmCommand(tuple(robot.joint_names[7:]), (1.0,), (tuple(right_goal),))
    assert robot.follow_arm_trajectory('right', right).accepted
    # the left arm carries on along its own line, untouched by the right arm's new trajectory
    for _ in range(10):
        robot.tick()
    np.testing.assert_allclose(robot.joints[:7], here[:7] + 0.05 * 20 * 0.02, atol=1e-12)
    stop = robot.follow_arm_trajectory('right', ArmCommand(tuple(robot.joint_names[7:])))
    assert stop.accepted
    held = robot.joints[7:]
    run_until_still(robot)
    np.testing.assert_allclose(robot.joints[:7], left_goal, atol=1e-12)
    np.testing.assert_array_equal(robot.joints[7:], held)
    assert np.abs(held - here[7:]).max() > 0.01, 'the right arm had moved before it was stopped'


def test_arms_trajectory_replaces_one_arm_and_keeps_the_other_exactly():
    limits = np.full(14, 1.0)
    old = JointTrajectory([np.zeros(14), np.full(14, 1.0)], limits)
    new_left = JointTrajectory([np.full(7, 0.3), np.full(7, -0.2)], np.full(7, 1.0))
    combined = ArmsTrajectory.replacing(old, 0.3, np.arange(7), new_left)
    for t in (0.0, 0.2, 0.5, 0.7, 2.0):
        np.testing.assert_allclose(combined.position(t)[7:], old.position(0.3 + t)[7:])
        np.testing.assert_allclose(combined.position(t)[:7], new_left.position(t))
        np.testing.assert_allclose(combined.velocity(t)[7:], old.velocity(0.3 + t)[7:])
    assert math.isclose(combined.duration, 0.7) and not combined.finished(0.6) and combined.finished(0.7)
    np.testing.assert_allclose(combined.final, np.concatenate([np.full(7, -0.2), np.full(7, 1.0)]))
    again = ArmsTrajectory.replacing(combined, 0.5, np.arange(7, 14), JointTrajectory.hold(np.full(7, 0.8), np.ones(7)))
    np.testing.assert_allclose(again.position(0.1)[:7], new_left.position(0.6))
    np.testing.assert_allclose(again.position(0.1)[7:], 0.8)


def test_arm_points_leave_out_the_start_and_time_every_point_in_whole_nanoseconds():
    trajectory = JointTrajectory([np.zeros(14), np.full(14, 0.1), np.full(14, 0.3)], np.full(14, 0.7))
    times, positions, velocities = arm_points(trajectory, slice(7, 14))
    np.testing.assert_allclose(times, [0.1 / 0.7, 0.3 / 0.7], atol=1e-9)
    assert all(t * 1e9 >= round(t * 1e9) - 1e-6 for t in times) and np.all(times >= trajectory.times[1:] - 1e-15)
    np.testing.assert_allclose(positions, [[0.1] * 7, [0.3] * 7])
    np.testing.assert_allclose(velocities, [[0.7] * 7, [0.0] * 7])


# ---- stops ----------------------------------------------------------------------------------------------

def _start_moving(robot, rig, ticks=15):
    target = robot.tool_positions() + [0.0, 0.0, -0.06]
    assert rig.command(robot, list(target)).accepted
    rig.run_on(robot)
    for _ in range(ticks):
        rig.tick(robot)
    assert robot.moving
    return target


@pytest.mark.parametrize('stop', ['estop', 'halt'])
def test_a_stop_holds_the_arms_where_they_were_measured_and_repeats_until_they_are_at_rest(robot, rig, stop):
    target = _start_moving(robot, rig)
    measured = robot.joints
    robot.tick()   # the arm moves on before the stop reaches it: it goes back to where it was measured
    assert np.abs(robot.joints - measured).max() > 1e-4
    sent = len(rig.sent)
    if stop == 'estop':
        rig.bridge.set_estop(True, 'e-stop asserted on /emergency_stop')
    else:
        rig.bridge.halt('halt requested on /robot/halt: test')
    assert len(rig.sent) == sent + 1, 'the stop goes out at once'
    for arm, command in rig.sent[-1].items():
        part = robot.kinematics.arm_slice(arm)
        assert command.times_s == (0.1,) and command.velocities == ((0.0,) * 7,)
        np.testing.assert_array_equal(command.positions[0], measured[part])
    assert rig.bridge.halted and rig.bridge.stopping and rig.bridge.trajectory is None
    # The first stop is lost on its way: the arm moves on, and the bridge sends the stop again stop_time_s later
    # (not every tick, which would start the controller's approach to the hold point over and over).
    statuses, repeats = [], []
    for step in range(60):
        sent = len(rig.sent)
        status = rig.tick(robot)
        statuses += [status] if status else []
        if not rig.bridge.stopping:
            break
        if len(rig.sent) > sent:
            repeats.append(step)
            if len(repeats) == 2:   # the second repeat reaches the controller
                rig.run_on(robot)
        before = len(rig.sent)
        rig.bridge.halt('halt requested on /robot/halt: again')   # as the planner repeats it
        assert len(rig.sent) == before, 'a halt asked for again while stopping sends nothing new'
    assert not rig.bridge.stopping, 'the stop repeated until the measured joints were at rest'
    assert len(repeats) >= 2 and repeats[0] == 4 and all(b - a == 5 for a, b in zip(repeats, repeats[1:])), repeats
    np.testing.assert_allclose(robot.joints, measured, atol=1e-12)
    assert np.abs(robot.tool_positions() - target).max() > 0.01, 'stopped short of the target'
    repeated = len(rig.sent)
    for _ in range(30):
        statuses += [s for s in [rig.tick(robot)] if s]
    assert len(rig.sent) == repeated, 'no stop is sent once the arms are at rest'
    final = statuses[-1]
    assert final['halted'] and final['phase'] == 'idle' and final['settled'] and final['halts'] == 1
    assert final['estop'] == (stop == 'estop')
    outcome = rig.command(robot, list(robot.tool_positions() + [0, 0, -0.01]))
    if stop == 'estop':
        assert not outcome.accepted and outcome.reason == ESTOP_REFUSAL
        rig.bridge.set_estop(False)
        assert rig.command(robot, list(robot.tool_positions() + [0, 0, -0.01])).accepted
    else:
        assert outcome.accepted
    assert not rig.bridge.halted


def test_the_empty_stop_message_and_a_stop_without_fresh_joints():
    made = Rig(ArmBridgeConfig(stop_message='empty'))
    try:
        made.bridge.joint_state(made.bridge.joint_names, np.zeros(14), np.zeros(14))
        made.bridge.halt('stop by an empty trajectory')
        assert all(c.is_stop for c in made.sent[-1].values())
        assert list(made.sent[-1]['left'].joint_names) == made.bridge.joint_names[:7]
    finally:
        made.bridge.close()
    made = Rig()
    try:
        made.bridge.halt('no joint states yet')   # nothing measured to hold: the empty stop is all there is
        assert all(c.is_stop for c in made.sent[-1].values())
        made.bridge.joint_state(made.bridge.joint_names, np.full(14, 0.2), np.zeros(14), made.clock.now)
        made.bridge.tick()   # measured at rest: that stop is over
        assert not made.bridge.stopping
        made.clock.advance(made.bridge.config.joint_state_timeout_s + 0.5)
        made.bridge.set_estop(True, 'e-stop with the joint states gone stale')
        for command in made.sent[-1].values():   # idle: held where the arms were last measured
            assert not command.is_stop and command.positions == ((0.2,) * 7,)
    finally:
        made.bridge.close()


def test_a_stop_with_stale_joint_states_holds_where_the_trajectory_has_the_arms_not_by_an_empty_message(robot):
    """joint_trajectory_controller refuses a trajectory without points (ros2_controllers since Humble): a stop
    that fell back to one while the joint states were late would never stop the arm."""
    rig = Rig(ArmBridgeConfig(motion=MotionConfig(max_travel_m=MAX_TRAVEL_M, max_tool_speed_mps=0.04)))
    try:
        _stop_with_stale_joint_states(robot, rig)
    finally:
        rig.bridge.close()


def _stop_with_stale_joint_states(robot, rig):
    target = _start_moving(robot, rig, ticks=3)   # a 1.5 s move
    trajectory, started_ns = rig.bridge.trajectory, rig.bridge.trajectory_start_ns
    for _ in range(int(rig.bridge.config.joint_state_timeout_s / 0.02) + 3):   # the arm moves on, unmeasured
        robot.tick()
        rig.clock.advance(0.02)
    assert robot.moving
    rig.bridge.halt('halt requested on /robot/halt: test')
    expected = trajectory.position((rig.clock.now - started_ns) * 1e-9)
    for arm, command in rig.sent[-1].items():
        assert not command.is_stop and command.velocities == ((0.0,) * 7,)
        np.testing.assert_allclose(command.positions[0], expected[robot.kinematics.arm_slice(arm)], atol=1e-12)
    rig.run_on(robot)
    for _ in range(20):
        robot.tick()
    assert not robot.moving
    np.testing.assert_allclose(robot.joints, expected, atol=1e-6)
    assert np.abs(robot.tool_positions() - target).max() > 0.01, 'stopped short of the target'


def test_the_dead_man_halts_a_motion_without_targets_or_heartbeats(robot):
    made = Rig(ArmBridgeConfig(motion=MotionConfig(max_travel_m=MAX_TRAVEL_M), stop=StopConfig(deadman_timeout_s=0.5)))
    try:
        assert made.command(robot, list(robot.tool_positions() + [0.0, 0.0, 0.15])).accepted   # 1.5 s
        made.run_on(robot)
        for _ in range(40):      # 0.8 s with heartbeats: moving on
            made.tick(robot)
            made.bridge.heartbeat()
        assert not made.bridge.halted and robot.moving
        for step in range(40):
            made.tick(robot)
            if made.bridge.halted:
                break
        assert made.bridge.halted and 'dead-man' in made.bridge.halt_reason
        assert 0.5 <= (step + 1) * 0.02 <= 0.56
        assert all(len(c.positions) == 1 for c in made.sent[-1].values())
    finally:
        made.bridge.close()


def test_a_target_whose_planning_a_halt_overtook_is_refused(robot, rig):
    plan = rig.bridge.planner.plan

    def plan_then_halt(*args):
        planned = plan(*args)
        rig.bridge.halt('halt during the planning')
        return planned
    rig.bridge.planner.plan = plan_then_halt
    outcome = rig.command(robot, list(robot.tool_positions() + [0, 0, -0.01]))
    assert not outcome.accepted and outcome.reason == 'dropped by a halt (halt during the planning)'
    assert all(c.positions == () or len(c.positions) == 1 for c in rig.sent[-1].values()), 'only the stop went out'


# ---- phase -----------------------------------------------------------------------------------------------

def test_phase_follows_the_trajectory_timing_then_the_measured_joints_then_the_settling_time(robot, rig):
    status = rig.tick(robot)
    assert status['phase'] == 'settling' and not status['settled']
    for _ in range(16):
        status = rig.tick(robot) or status
    assert status['phase'] == 'idle' and status['settled'] and status['joint_states'] == 'ok'
    assert rig.command(robot, list(robot.tool_positions() + [0, 0, -0.02])).accepted
    # not yet run by the robot: the measured joints are still, but the bridge's own trajectory runs
    status = rig.bridge.tick()
    assert status['phase'] == 'moving' and status['commands_accepted'] == 1
    rig.run_on(robot)
    phases = [status['phase']]
    while robot.moving or phases[-1] != 'idle':
        status = rig.tick(robot)
        if status:
            phases.append(status['phase'])
        assert len(phases) < 10
    assert phases == ['moving', 'settling', 'idle'], phases
    assert status['last_command_stamp_ns'] is not None and status['stamp_ns'] == rig.clock.now


def test_an_arm_that_starts_late_counts_as_moving_until_it_got_there_or_the_goal_time_ran_out(robot, rig):
    statuses = [s for s in (rig.tick(robot) for _ in range(20)) if s]
    assert statuses[-1]['settled']
    outcome = rig.command(robot, list(robot.tool_positions() + [0, 0, -0.02]))
    assert outcome.accepted
    duration_s = outcome.details['duration_s']
    ticks = int(duration_s / 0.02) + 10   # the trajectory's time is over, the arm has not moved yet
    statuses = [s for s in (rig.tick(robot) for _ in range(ticks)) if s]
    assert [s['phase'] for s in statuses] == ['moving'] and statuses[0]['goal_reached'] is False
    rig.run_on(robot)   # now it starts
    while robot.moving:
        statuses += [s for s in [rig.tick(robot)] if s]
    for _ in range(20):
        statuses += [s for s in [rig.tick(robot)] if s]
    assert [s['phase'] for s in statuses] == ['moving', 'settling', 'idle'] and statuses[-1]['goal_reached']
    # an arm that never moves: settled once goal_time_s is over, saying the goal was not reached
    assert rig.command(robot, list(robot.tool_positions() + [0, 0, -0.02])).accepted
    seconds, status = 0.0, None
    while not (status and status['settled']):
        rig.bridge.heartbeat()   # the commander is alive: no dead-man halt while the bridge waits for the arm
        status = rig.tick(robot) or status
        seconds += 0.02
        assert seconds < 3.0
    assert status['goal_reached'] is False
    assert seconds >= duration_s + rig.bridge.config.goal_time_s + rig.bridge.config.settle_time_s - 0.03


def test_measured_joints_in_pieces_and_velocities_from_positions():
    measured = MeasuredJoints(['a', 'b'])
    assert measured.update(['a'], [0.0], [], 5, 1_000_000_000) is None
    assert 'no joint_states received for b' in measured.problem(1_000_000_000, 0.5)
    measured.update(['b', 'gripper'], [1.0, 3.0], [], 6, 1_000_000_000)
    assert measured.problem(1_000_000_000, 0.5) is None
    assert not measured.at_rest(1_000_000_000, 0.5, 0.01), 'no velocity known yet'
    measured.update(['a', 'b'], [0.1, 1.0], [], 7, 1_100_000_000)
    np.testing.assert_allclose(measured.velocities, [1.0, 0.0])
    measured.update(['a', 'b'], [0.1, 1.0], [0.0, 0.0], 8, 1_200_000_000)
    assert measured.at_rest(1_200_000_000, 0.5, 0.01)
    assert 'names but' in measured.update(['a', 'b'], [0.1], [], 9, 1_300_000_000)


def test_config_refuses_unknown_stop_messages_and_bad_times():
    with pytest.raises(ValueError, match='stop_message'):
        ArmBridgeConfig(stop_message='brake')
    with pytest.raises(ValueError, match='stop_time_s'):
        ArmBridgeConfig(stop_time_s=0.0)
    assert ArmBridgeConfig().motion == MotionConfig()


def test_joint_trajectory_messages_round_trip():
    from garment_insertion_ros.ros.joint_trajectory import arm_command_to_msg, msg_to_arm_command
    command = ArmCommand(('a', 'b'), (0.25, 1.000000001), ((0.1, 0.2), (0.3, 0.4)), ((0.5, 0.6), (0.0, 0.0)))
    msg = arm_command_to_msg(command)
    assert msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0, 'stamp 0: start on receipt'
    assert (msg.points[1].time_from_start.sec, msg.points[1].time_from_start.nanosec) == (1, 1)
    back = msg_to_arm_command(msg)
    assert back.joint_names == command.joint_names and back.positions == command.positions
    assert back.velocities == command.velocities
    np.testing.assert_allclose(back.times_s, command.times_s, atol=1e-12)
    stop = msg_to_arm_command(arm_command_to_msg(ArmCommand(('a', 'b'))))
    assert stop.is_stop and stop.velocities == ()
