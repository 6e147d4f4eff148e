"""Pure watchdog helpers: staleness, tracking, step gating, reply deadlines, rate-limited logging."""
import numpy as np

from garment_insertion_ros.control import watchdog


def test_staleness_reports_never_received_and_too_old_with_the_limit():
    assert watchdog.staleness_reason('opening', None, 10.0, 0.5) == 'no opening received yet'
    assert watchdog.staleness_reason('opening', 9.8, 10.0, 0.5) is None
    reason = watchdog.staleness_reason('opening', 9.0, 10.0, 0.5)
    assert '1.00 s old' in reason and 'max_age 0.50 s' in reason


def test_a_stamp_from_another_clock_is_told_apart_from_latency():
    now_s = 1_797_594_626.0
    assert watchdog.clock_mismatch_reason('opening', int((now_s - 0.8) * 1e9), now_s) is None   # latency
    assert watchdog.clock_mismatch_reason('opening', None, now_s) is None
    replayed = watchdog.clock_mismatch_reason('opening', int((now_s - 522_044.8) * 1e9), now_s)
    assert '522045 s behind' in replayed and 'use_sim_time' in replayed and 'refuse' in replayed
    assert 'ahead of' in watchdog.clock_mismatch_reason('opening', int((now_s + 30.0) * 1e9), now_s)
    assert 'behind' in watchdog.clock_mismatch_reason('opening', 0, now_s)   # unstamped


def test_tracking_error_is_the_worse_gripper():
    commanded = np.zeros((2, 3))
    measured = np.array([[0.0, 0.0, 0.01], [0.03, 0.04, 0.0]])
    assert np.isclose(watchdog.gripper_tracking_error(measured, commanded), 0.05)


def test_tracking_counts_only_after_the_motion_timeout():
    commanded = np.zeros((2, 3))
    far = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.0]])
    assert watchdog.tracking_reason(far, commanded, 0.02, 0.5, 2.0) is None  # still moving
    reason = watchdog.tracking_reason(far, commanded, 0.02, 2.5, 2.0)
    assert '100.0 mm' in reason and 'tracking_tolerance 20.0 mm' in reason
    assert watchdog.tracking_reason(commanded, commanded, 0.02, 2.5, 2.0) is None
    assert watchdog.tracking_reason(far, None, 0.02, 9.0, 2.0) is None  # nothing commanded yet


def test_finite_reason():
    assert watchdog.finite_reason('body', np.zeros((0, 3))) == 'body is empty'
    assert 'NaN/inf' in watchdog.finite_reason('body', np.array([[np.nan, 0, 0], [np.inf, 0, 0]]))
    assert watchdog.finite_reason('body', np.ones((4, 3))) is None


def test_step_gate_waits_for_arrival_then_a_newer_observation():
    gate = watchdog.StepGate(arrival_tolerance_m=0.005)
    assert gate.ready(None, None, 0.0)  # nothing commanded: plan right away
    target = np.array([[0.0, 0.0, 0.1], [0.2, 0.0, 0.1]])
    gate.commanded(target, now_s=1.0)
    start = target + [0.0, 0.0, 0.05]
    assert not gate.ready(start, observation_stamp_s=1.5, now_s=1.5)  # not arrived
    assert not gate.ready(target, observation_stamp_s=1.9, now_s=2.0)  # arrived at 2.0; frame older
    assert gate.ready(target, observation_stamp_s=2.1, now_s=2.1)
    assert np.isclose(gate.seconds_since_command(3.0), 2.0)
    gate.clear()
    assert gate.ready(None, None, 5.0)


def test_step_gate_lets_the_cloth_settle_after_arrival():
    gate = watchdog.StepGate(arrival_tolerance_m=0.005, settle_time_s=0.3)
    target = np.zeros((2, 3))
    gate.commanded(target, now_s=0.0)
    assert not gate.ready(target, observation_stamp_s=1.0, now_s=1.0)  # arrives at 1.0
    assert not gate.ready(target, observation_stamp_s=1.2, now_s=1.2)  # still settling
    assert gate.ready(target, observation_stamp_s=1.31, now_s=1.31)


def test_settled_gate_plans_only_from_observations_after_the_robot_settled_on_the_last_command():
    gate = watchdog.SettledGate()
    assert gate.waiting_for(None, 10, 10) == 'the robot motion status'
    idle = {'phase': 'idle', 'settled': True, 'stamp_ns': 100, 'last_command_stamp_ns': None}
    assert 'after the robot settled' in gate.waiting_for(idle, 99, 150)    # frame from before the rest
    assert 'gripper poses' in gate.waiting_for(idle, 150, 99)
    assert gate.waiting_for(idle, 100, 100) is None                        # first decision: at rest
    gate.commanded(150)                                                     # planned from the frame at 150
    assert 'execute' in gate.waiting_for(idle, 300, 300)                    # the robot's old rest
    moving = {'phase': 'moving', 'settled': False, 'stamp_ns': 200, 'last_command_stamp_ns': 150}
    assert 'settle (moving)' in gate.waiting_for(moving, 300, 300)
    settled = {'phase': 'idle', 'settled': True, 'stamp_ns': 400, 'last_command_stamp_ns': 150}
    assert gate.waiting_for(settled, 390, 420) is not None                  # a frame of the cloth still settling
    assert gate.waiting_for(settled, 400, 420) is None
    gate.clear()
    assert gate.waiting_for(idle, 100, 100) is None


def test_settled_gate_lets_a_follow_move_go_on_once_the_arms_arrived():
    gate = watchdog.SettledGate()
    settling = {'phase': 'settling', 'settled': False, 'stamp_ns': 400, 'last_command_stamp_ns': 150}
    gate.commanded(150)
    assert 'settle (settling)' in gate.waiting_for(settling, 410, 410)      # a planned move: the cloth at rest
    gate.commanded(150, arrival_only=True)
    moving = dict(settling, phase='moving', stamp_ns=200)
    assert 'settle (moving)' in gate.waiting_for(moving, 300, 300)          # the arms still on their way
    assert gate.waiting_for(settling, 390, 410) is not None                 # a frame from before they arrived
    assert gate.waiting_for(settling, 400, 410) is None
    gate.commanded(160)                                                     # the next command: full settling
    assert gate.waiting_for(dict(settling, last_command_stamp_ns=160), 410, 410) is not None
    gate.commanded(170, arrival_only=True)
    gate.clear()
    assert not gate.arrival_only


def test_reply_deadline_fails_then_recovers():
    deadline = watchdog.ReplyDeadline('dynamics', 0.5)
    assert deadline.reason() is None
    deadline.timed_out(0.51)
    assert 'no dynamics reply within 0.50 s' in deadline.reason()
    deadline.succeeded()
    assert deadline.reason() is None


def test_rate_limited_logger_counts_suppressed_repeats():
    lines, now = [], [0.0]
    log = watchdog.RateLimitedLogger(lines.append, period_s=1.0, clock=lambda: now[0])
    assert log('depth', 'bad depth')
    for t in (0.1, 0.2, 0.3):
        now[0] = t
        assert not log('depth', 'bad depth')
    assert log('encoding', 'bad encoding')  # other keys are independent
    assert log.suppressed('depth') == 3
    now[0] = 1.2
    assert log('depth', 'bad depth')
    assert lines == ['bad depth', 'bad encoding', 'bad depth (3 more like this in the last 1.2 s)']
    assert log.suppressed('depth') == 0



def test_rclpy_loggers_of_different_severities_can_share_the_helper():
    from rclpy.logging import get_logger
    logger = get_logger('watchdog_test')
    errors = watchdog.RateLimitedLogger(logger.error, period_s=0.0)
    warnings = watchdog.RateLimitedLogger(logger.warning, period_s=0.0)
    for _ in range(2):  # rclpy raised 'Logger severity cannot be changed between calls' here before
        assert errors('a', 'an error')
        assert warnings('b', 'a warning')
