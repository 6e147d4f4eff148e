"""The whole system as real processes over DDS: fake_robot_node, perception_node, dynamics_node and
mpc_node. Every published target is recorded and re-checked against the guard's rules (0 unsafe)."""
import json
import time

import numpy as np
import pytest
from std_msgs.msg import String
from std_srvs.srv import Trigger

from garment_insertion_ros.nodes.dynamics_parameters import SHIPPED_CHECKPOINT
from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor, unsafe_targets
from garment_insertion_ros.control.task_parameters import scenario_task
from garment_insertion_ros.ros.qos import latched_qos
from helpers.polling import wait_until
from node_fixtures import Collector, call_service, guard_limits_for, start_node, untrained_checkpoint

ARRIVAL = 0.005


def _stack(processes, scenario, checkpoint):
    robot = start_node(processes, 'fake_robot_node', {'scene': scenario})
    start_node(processes, 'perception_node')
    start_node(processes, 'dynamics_node', {'checkpoint': str(checkpoint)})
    return robot


def _planner(processes, scenario, **parameters):
    return start_node(processes, 'mpc_node', dict({'scenario': scenario, 'arrival_tolerance': ARRIVAL}, **parameters))


def _assert_safe(monitor, scenario):
    records = monitor.targets_since(0.0)
    limits = guard_limits_for(scenario_task(scenario).scale, scenario)
    unsafe = unsafe_targets(records, limits, slack=ARRIVAL + 1e-4)
    assert unsafe == [], f'{len(unsafe)} of {len(records)} published targets break a guard rule: {unsafe[:5]}'
    return len(records)


def _wait_targets(monitor, planner, count, timeout_s):
    start = monitor.target_count()

    def arrived():
        assert planner.popen.poll() is None, f'the planner exited:\n{planner.output[-3000:]}'
        return monitor.target_count() >= start + count
    try:
        wait_until(arrived, timeout_s, message=f'{count} more targets')
    except AssertionError as exc:  # a planner that sent nothing, or one that DDS never connected to the test?
        raise AssertionError(f'{exc}: planner status {monitor.state()}, publishers matched at the test '
                             f'{monitor.matched_publishers()}, nodes seen {monitor.node.get_node_names()}') from exc


def test_controller_by_parameter_and_emergency_stop_mid_motion_on_the_full_stack(processes, ros_node, tmp_path):
    scenario = 'gown_head'
    _stack(processes, scenario, untrained_checkpoint(tmp_path / 'argcn.pt'))
    node = ros_node('system_check')
    monitor = EpisodeMonitor(node)
    # visual_feedback needs no dynamics reply: the monitor must know the poses and body before its first target
    wait_until(lambda: monitor.grippers is not None and monitor.body is not None, 120,
               message='gripper poses and body cloud at the monitor')
    planner = _planner(processes, scenario, controller='visual_feedback')
    _wait_targets(monitor, planner, 2, 120)
    assert monitor.state()['controller'] == 'visual_feedback'

    # The same stack with the paper's MPC, asking the dynamics_node over ROS. The e-stop is tested on it:
    # visual feedback goes one way only and, near the head, the guard holds every step of it.
    assert planner.stop() == 0, planner.output[-2000:]
    planner = _planner(processes, scenario, controller='mpc', dynamics='remote')
    wait_until(lambda: monitor.state().get('controller') == 'mpc', 60, message='the mpc planner status')
    _wait_targets(monitor, planner, 1, 60)

    # E-stop while the arms move: the robot reports a halt (sent by the planner on /robot/halt), then nothing.
    motion = Collector(node, String, '/robot/motion_status', latched_qos(depth=10))
    restarts = []

    def moving():
        # An episode can end before a motion is seen: restart it (the planner plans again from where the
        # robot is) rather than wait for targets that never come.
        if monitor.state().get('state') == 'done' and len(restarts) < 5:
            restarts.append(monitor.state().get('result'))
            assert call_service(node, Trigger, '/mpc_node/restart', Trigger.Request()).success
            wait_until(lambda: monitor.state().get('state') != 'done', 10, message='the restarted episode')
        records = monitor.targets_since(0.0)
        return monitor.grippers is not None and records and \
            np.linalg.norm(monitor.grippers - records[-1].targets, axis=1).max() > 0.004
    try:
        wait_until(moving, 60, interval_s=0.005, message='arms moving towards a target')
    except AssertionError as exc:  # say what the planner was doing
        raise AssertionError(f'{exc}; planner {monitor.state()}, episodes restarted after {restarts}') from exc
    before = monitor.target_count()
    asked_ns = time.time_ns()
    assert call_service(node, Trigger, '/mpc_node/emergency_stop', Trigger.Request()).success

    def halted():
        hits = [json.loads(m.data) for m in motion.messages]
        hits = [h for h in hits if h.get('halted') and h['stamp_ns'] >= asked_ns]
        return hits[0] if hits else None
    wait_until(halted, 5, interval_s=0.01, message='the robot reporting halted')
    assert 'halt requested' in halted()['halt_reason']
    assert (halted()['stamp_ns'] - asked_ns) * 1e-9 < 1.0, 'halted within a bound (robot stamp - request)'
    here = monitor.grippers.copy()
    time.sleep(1.5)
    assert monitor.target_count() == before, 'motion published during the e-stop'
    assert np.linalg.norm(monitor.grippers - here, axis=1).max() < 1e-4, 'arms did not stop'
    assert monitor.state()['state'] == 'estopped'
    assert call_service(node, Trigger, '/mpc_node/restart', Trigger.Request()).success
    _wait_targets(monitor, planner, 1, 60)
    _assert_safe(monitor, scenario)


# One head and one hand scenario. The scarf and the sleeve are not used here: in simulation the MPC with
# the shipped checkpoint mostly catches them on the body (results/control/results.md: scarf 0/10, sleeve
# 4/10). The hand runs on the simulator's ground-truth clouds, so that the gown covers perception in the loop.
# Deterministic: the planner plans in lock-step with the fake robot (only from clouds and gripper poses
# stamped after /robot/motion_status reported the robot settled after the previous target, and only with
# every input present); a decision that misses its dynamics reply keeps the MPC's random state; the monitor
# has the gripper pose and body cloud and sees the planner before the dynamics_node (without which the
# planner cannot decide) starts, so it records and re-checks every target.
# With seed 0, the same observations give the same targets however the processes are scheduled. From the
# camera the first decisions agree from run to run and later ones part (perception's trackers follow the
# frames they saw while the arms moved), so that episode's outcome is measured by the evaluation, not here.
@pytest.mark.parametrize('scenario, observation_source', [('gown_head', 'perception'), ('jacket_hand', 'ground_truth')])
def test_full_episode_reaches_success(processes, ros_node, scenario, observation_source):
    # Targets are re-checked against the body cloud the planner itself used.
    body_topic = '/perception/body_points' if observation_source == 'perception' else '/sim/body_points'
    node = ros_node('episode_check')
    monitor = EpisodeMonitor(node, body_topic=body_topic)
    # with perception in the loop, the body is captured before the garment comes into the camera's view
    start_node(processes, 'fake_robot_node', {'scene': scenario,
                                              'garment_after_body_capture': observation_source == 'perception'})
    start_node(processes, 'perception_node')
    wait_until(lambda: monitor.grippers is not None and monitor.body is not None and monitor.sim(), 120,
               message='gripper poses, body cloud and simulator status at the monitor')
    # The planner cannot decide before the dynamics_node answers: the monitor sees it before its first target.
    _planner(processes, scenario, controller='mpc', dynamics='remote', observation_source=observation_source)
    wait_until(lambda: monitor.state() and node.count_publishers('/bimanual_target') >= 1, 60,
               message='the planner, seen by the monitor')
    start_node(processes, 'dynamics_node', {'checkpoint': str(SHIPPED_CHECKPOINT)})
    ended = wait_until(lambda: monitor.state().get('state') == 'done' or monitor.sim().get('failure'), 240,
                       interval_s=0.2, message='the end of the episode')
    assert ended
    if observation_source == 'perception':
        # From the camera the outcome varies from run to run (the perceived depth is off by -10..+7 mm and the
        # back of the band is hidden under the skull): in clean-clone runs the gown caught on the head or ended
        # a few mm short in 4 of 12 CI runs, where 24 of 24 offline trials from this start succeeded. The
        # rate is the evaluation's (results/perception/README.md); here the episode must end through all four
        # nodes with every target safe and the garment never stretched past its limit on the head (a catch is a
        # harm to the person, not an outcome), and whether it ended at success is printed for the record.
        _assert_safe(monitor, scenario)
        sim, state = monitor.sim(), monitor.state()
        assert not sim.get('failure'), f"the cloth passed its strain limit ({sim.get('failure')}): {sim}"
        print(f"\n[system, perception] planner {state.get('result')} after {state.get('step')} targets; simulator "
              f"failure {sim.get('failure')}, success {sim.get('success')}, depth quantile "
              f"{sim.get('depth_quantile_m', float('nan')) * 1e3:.1f} mm, coverage {sim.get('coverage')}")
        return
    sim = monitor.sim()
    assert not sim.get('failure'), f"the cloth passed its strain limit ({sim.get('failure')}): {sim}"
    # The simulator's status after the last motion settled.
    wait_until(lambda: monitor.sim().get('phase') == 'idle' and monitor.sim().get('step') == monitor.state().get('step'),
               30, interval_s=0.1, message='the simulator at rest after the last target')
    time.sleep(0.6)  # one more status period (2 Hz), taken at rest
    sim = monitor.sim()
    state = monitor.state()
    assert state.get('result') == 'success', f'the planner did not call a success: {state}, simulator {sim}'
    assert sim.get('success'), f'episode ended without success: planner {state}, simulator {sim}'
    _assert_safe(monitor, scenario)


def test_targets_the_robot_refuses_are_replanned_then_end_the_episode_as_robot_refused(processes, ros_node):
    """A robot that refuses every step (max_travel 1 mm against 25 mm steps): the planner does not wait for
    a motion that never comes; it plans again from the unchanged state and, after
    evaluation.max_consecutive_holds (5) refusals in a row, ends the episode and says why."""
    scenario = 'scarf_head'
    node = ros_node('refusal_check')
    monitor = EpisodeMonitor(node, body_topic='/sim/body_points', body_latched=False)  # no perception here
    # The planner first, and seen by the monitor, so that the monitor is subscribed to its targets before the
    # robot's first observations let it plan (the visual-feedback targets follow within milliseconds).
    _planner(processes, scenario, controller='visual_feedback', observation_source='ground_truth')
    wait_until(lambda: monitor.state() and node.count_publishers('/bimanual_target') >= 1, 60,
               message='the planner, seen by the monitor')
    start_node(processes, 'fake_robot_node', {'scene': scenario, 'max_travel': 0.001})
    wait_until(lambda: monitor.grippers is not None and monitor.body is not None, 120,
               message='gripper poses and body cloud at the monitor')
    start = monitor.grippers.copy()
    wait_until(lambda: monitor.state().get('result') == 'robot_refused', 60,
               message=f'the episode ended as robot_refused (planner status {monitor.state()})')
    status = monitor.state()
    assert status['state'] == 'done' and status['robot_refusals'] == 5 and monitor.target_count() == 5
    assert 'travel' in status['last_robot_refusal']      # the robot's own reason reaches the planner's status
    time.sleep(1.0)
    assert monitor.target_count() == 5, 'targets published after the episode ended'
    assert np.linalg.norm(monitor.grippers - start, axis=1).max() < 1e-3, 'the robot moved'
