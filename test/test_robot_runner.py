"""The simulation thread: paced ticks, latest-target-wins mailbox, pause, reset, errors that do not kill it,
and the robot's own stop rules (halt, e-stop, dead-man, target age)."""
import threading
import time

import numpy as np
import pytest

from garment_insertion_ros.robot.fake_robot import FakeRobot
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.runner import RobotRunner
from garment_insertion_ros.robot.sim_adapter import open_scene
from garment_insertion_ros.robot.stop import FirstCopies
from helpers.polling import wait_until


class RecordingListener:
    def __init__(self):
        self.lock = threading.Lock()
        self.states, self.cameras, self.statuses, self.commands, self.errors = [], [], [], [], []
        self.tags = []

    def on_state(self, state):
        with self.lock:
            self.states.append(state)

    def on_camera(self, frame, opening, body):
        with self.lock:
            self.cameras.append((frame.rgb.shape, opening.shape, body.shape))

    def on_status(self, status):
        with self.lock:
            self.statuses.append(status)

    def on_command(self, outcome, source, tag):
        with self.lock:
            self.commands.append((outcome, source))
            self.tags.append(tag)

    def on_error(self, text):
        with self.lock:
            self.errors.append(text)


@pytest.fixture
def running(request):
    env, scene, monitor = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene), task_monitor_factory=monitor)
    assert robot.reset(0).accepted
    listener = RecordingListener()
    runner = RobotRunner(robot, listener, camera_period_s=0.2, status_period_s=0.1)
    runner.start()
    yield runner, robot, listener
    runner.stop()
    robot.close()


def test_publishes_state_camera_and_status_at_their_rates(running):
    runner, robot, listener = running
    wait_until(lambda: len(listener.cameras) >= 2 and len(listener.statuses) >= 3, 30.0, message='camera + status')
    assert len(listener.states) > len(listener.cameras), 'state every control period, camera less often'
    rgb_shape, opening_shape, _ = listener.cameras[-1]
    assert rgb_shape == (480, 640, 3) and opening_shape[1] == 3   # the scene's camera
    assert listener.statuses[-1]['running'] is True and listener.errors == []


def test_a_target_waiting_to_be_planned_is_replaced_and_reported():
    env, scene, _ = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene))
    assert robot.reset(0).accepted
    listener = RecordingListener()
    runner = RobotRunner(robot, listener)
    tools = robot.tool_positions()
    first, second = list(tools + [0, 0, -0.01]), list(tools + [0, 0, -0.02])
    # the thread is not started: both wait in the mailbox
    runner.submit_target(first, source='first', tag=1, stamp_ns=time.time_ns())
    runner.submit_target(second, source='second', tag=2, stamp_ns=time.time_ns())
    assert [(o.accepted, source) for o, source in listener.commands] == [(False, 'first')]
    assert listener.tags == [1]   # the refusal names the target it refuses
    assert 'superseded' in listener.commands[0][0].reason
    runner.start()
    try:
        wait_until(lambda: len(listener.commands) == 2, 10.0, message='the second target planned')
        assert listener.commands[1][0].accepted and listener.commands[1][1] == 'second' and listener.tags[1] == 2
        wait_until(lambda: not robot.moving and not robot.settling, 30.0, message='motion finished')
        np.testing.assert_allclose(robot.tool_positions(), second, atol=robot.config.ik_position_tolerance_m)
    finally:
        runner.stop()
        robot.close()


def test_pause_freezes_robot_time_and_reset_waits_for_the_thread(running):
    runner, robot, listener = running
    runner.set_running(False)
    wait_until(lambda: listener.statuses and listener.statuses[-1]['running'] is False, 5.0)
    frozen = robot.robot_time
    count = len(listener.states)
    wait_until(lambda: len(listener.states) > count + 10, 10.0, message='state while paused')
    assert robot.robot_time == frozen
    runner.set_running(True)
    runner.submit_target(list(robot.tool_positions() + [0, 0, -0.02]), stamp_ns=time.time_ns())
    wait_until(lambda: robot.commands_accepted == 1, 10.0)
    outcome = runner.request_reset(0)
    assert outcome.accepted and robot.commands_accepted == 0 and not robot.moving


def test_an_exception_in_a_tick_is_reported_and_the_loop_goes_on(running, monkeypatch):
    runner, robot, listener = running
    calls = {'n': 0}
    original = robot.tick

    def flaky_tick():
        calls['n'] += 1
        if calls['n'] == 3:
            raise RuntimeError('injected physics failure')
        return original()
    monkeypatch.setattr(robot, 'tick', flaky_tick)
    wait_until(lambda: listener.errors, 10.0, message='the error reported')
    assert 'injected physics failure' in listener.errors[0]
    wait_until(lambda: calls['n'] > 10, 10.0, message='ticks continuing after the error')


def test_robot_time_never_runs_ahead_of_the_wall_clock_when_woken_often(running):
    runner, robot, listener = running
    started_wall, started_robot = time.monotonic(), robot.robot_time
    tools = robot.tool_positions()
    for index in range(300):   # every submission wakes the thread
        runner.submit_target(list(tools + [0, 0, -0.0001 * (index % 10)]), stamp_ns=time.time_ns())
        runner.refuse_input('test refusal', 'flood')
        time.sleep(0.002)
    elapsed_wall = time.monotonic() - started_wall
    assert robot.robot_time - started_robot <= elapsed_wall + 2 * robot.config.control_period_s
    wait_until(lambda: robot.commands_refused >= 300, 10.0, message='every input refusal counted')


# --- the robot's own stop rules ----------------------------------------------------------------------------

def _slow_robot(stop_config=None):
    """A started runner whose arms take seconds for a 10 cm move (max tool speed 2 cm/s)."""
    from garment_insertion_ros.robot.fake_robot import FakeRobotConfig
    env, scene, _ = open_scene('scarf_head')
    robot = FakeRobot(env, scene_frame_for(scene), FakeRobotConfig(max_tool_speed_mps=0.02))
    assert robot.reset(0).accepted
    listener = RecordingListener()
    runner = RobotRunner(robot, listener, camera_period_s=1.0, status_period_s=1.0, stop_config=stop_config)
    runner.start()
    return runner, robot, listener


def _start_long_move(runner, robot, listener):
    start = robot.tool_positions()
    runner.submit_target(list(start + [0, 0, -0.1]), stamp_ns=time.time_ns())
    wait_until(lambda: robot.moving and np.abs(robot.tool_positions() - start).max() > 0.002, 10.0,
               message='the arms moving')
    return start


def _assert_stays_put(robot, seconds=0.5):
    here = robot.tool_positions()
    time.sleep(seconds)
    np.testing.assert_allclose(robot.tool_positions(), here, atol=1e-9)


def test_a_halt_stops_a_motion_where_it_is_and_the_state_says_halted():
    runner, robot, listener = _slow_robot()
    try:
        start = _start_long_move(runner, robot, listener)
        runner.request_halt('test halt')
        wait_until(lambda: listener.states[-1].halted, 2.0, interval_s=0.005, message='a halted state')
        state = listener.states[-1]
        assert not state.moving and state.halt_reason == 'test halt' and state.halts == 1
        _assert_stays_put(robot)
        assert 0.002 < np.abs(robot.tool_positions() - start).max() < 0.09, 'stopped short of the target'
        runner.request_halt('again')   # a robot at rest: nothing changes, nothing is counted twice
        time.sleep(0.2)
        assert listener.states[-1].halts == 1 and listener.states[-1].halted
        runner.submit_target(list(robot.tool_positions() + [0, 0, -0.01]), stamp_ns=time.time_ns())
        wait_until(lambda: not listener.states[-1].halted, 5.0, message='a new command ends the halted state')
    finally:
        runner.stop()
        robot.close()


def test_the_estop_halts_refuses_every_target_while_asserted_and_resumes_nothing():
    runner, robot, listener = _slow_robot()
    try:
        _start_long_move(runner, robot, listener)
        runner.set_estop(True)
        wait_until(lambda: listener.states[-1].halted and listener.states[-1].estop, 2.0, interval_s=0.005)
        seen = len(listener.commands)
        runner.submit_target(list(robot.tool_positions() + [0, 0, -0.01]), source='during', stamp_ns=time.time_ns())
        wait_until(lambda: len(listener.commands) > seen, 5.0, message='the target answered')
        outcome, source = listener.commands[-1]
        assert source == 'during' and not outcome.accepted and 'e-stop' in outcome.reason
        _assert_stays_put(robot)
        runner.set_estop(False)
        _assert_stays_put(robot)   # releasing it resumes nothing
        runner.submit_target(list(robot.tool_positions() + [0, 0, -0.01]), source='after', stamp_ns=time.time_ns())
        wait_until(lambda: listener.commands[-1][1] == 'after', 5.0)
        assert listener.commands[-1][0].accepted
    finally:
        runner.stop()
        robot.close()


def test_the_dead_man_halts_a_motion_when_targets_and_heartbeats_stop():
    from garment_insertion_ros.robot.stop import StopConfig
    runner, robot, listener = _slow_robot(StopConfig(deadman_timeout_s=0.5))
    try:
        _start_long_move(runner, robot, listener)
        for _ in range(10):   # heartbeats keep it going past the timeout
            time.sleep(0.1)
            runner.alive()
        silent = time.monotonic()
        assert robot.moving and not robot.halted
        wait_until(lambda: robot.halted, 3.0, interval_s=0.01, message='the dead-man halt')
        assert 0.45 < time.monotonic() - silent, 'halted before the timeout'
        assert 'dead-man' in robot.halt_reason and not robot.moving
        _assert_stays_put(robot)
    finally:
        runner.stop()
        robot.close()


# Stamps relative to when the test runs (not to collection, which may be minutes earlier).
@pytest.mark.parametrize('stamp, reason', [('none', 'not stamped'), ('zero', 'not stamped'),
                                           ('5 s ago', 's old'), ('60 s ahead', 'in the future')])
def test_stale_unstamped_or_future_targets_are_refused(stamp, reason):
    from garment_insertion_ros.robot.stop import StopConfig
    stamp_ns = {'none': None, 'zero': 0, '5 s ago': time.time_ns() - 5_000_000_000,
                '60 s ahead': time.time_ns() + 60_000_000_000}[stamp]
    runner, robot, listener = _slow_robot(StopConfig(max_target_age_s=1.0))
    try:
        runner.submit_target(list(robot.tool_positions() + [0, 0, -0.01]), stamp_ns=stamp_ns)
        wait_until(lambda: listener.commands, 5.0, message='the target answered')
        outcome, _ = listener.commands[-1]
        assert not outcome.accepted and reason in outcome.reason
        assert robot.commands_accepted == 0 and not robot.moving
    finally:
        runner.stop()
        robot.close()


def test_a_stop_sample_heard_on_both_subscriptions_is_passed_once():
    copies = FirstCopies(remembered=4)
    assert copies.first(1_000, 1) and not copies.first(1_000, 1)     # the same sample, the other subscription
    assert copies.first(2_000, 2) and copies.first(1_500, 1)          # a later one; another publisher's
    assert copies.first(0, None) and copies.first(None, None)         # no source time: always passed
    for k in range(4):
        copies.first(10_000 + k, k)
    assert copies.first(1_000, 1)                                     # remembered only the last few
