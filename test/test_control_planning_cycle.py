"""PlanningCycle (control/planner.py) without ROS: perception refusing frames ends an episode as
perception_lost, as the offline evaluation's SimObserver does, but not while the stack starts; a body
moving fast while the cloth settles is followed at once."""
import numpy as np

from control_fixtures import cylinder_cloud, head_task, ring_through, start_observation
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.planner import PlannerInputs, PlannerLimits, PlanningCycle


def _cycle_and_inputs():
    config = load_control_config()
    task = head_task()
    body = cylinder_cloud(radius=0.5)
    obs = start_observation(body)
    planner = PlanningCycle(task, config, make_controller('visual_feedback', task, config), PlannerLimits(),
                            lock_step=True)
    inputs = PlannerInputs(opening=obs.opening, opening_stamp_ns=2, opening_received_s=0.0, body=body,
                           body_stamp_ns=2, body_received_s=0.0, grippers=obs.grippers, grippers_stamp_ns=2,
                           grippers_received_s=0.0,
                           robot_motion={'settled': True, 'stamp_ns': 1, 'last_command_stamp_ns': None})
    return planner, inputs, config['evaluation']['max_lost_frames']


def test_refused_frames_before_the_first_decision_end_nothing():
    planner, inputs, max_lost = _cycle_and_inputs()
    inputs.refused_stamps_ns, inputs.last_refusal = tuple(range(max_lost + 1)), 'no_camera_info'
    result = planner.cycle(inputs, now_s=0.1)
    assert result.state == 'moving' and result.targets is not None, result


def test_refused_frames_while_waiting_for_an_opening_end_the_episode_as_perception_lost():
    planner, inputs, max_lost = _cycle_and_inputs()
    first = planner.cycle(inputs, now_s=0.1)
    assert first.state == 'moving' and first.targets is not None, first
    planner.published(first, now_s=0.1)
    # the robot executed it and is at rest again; perception refuses every frame since
    inputs.robot_motion = {'settled': True, 'stamp_ns': 10, 'last_command_stamp_ns': first.stamp_ns}
    inputs.grippers, inputs.grippers_stamp_ns, inputs.grippers_received_s = np.asarray(first.targets), 11, 0.3
    inputs.opening_received_s = 0.3       # the last opening is not stale yet: the planner waits for a new one
    inputs.last_refusal = 'too_few_points: 10 contour points'
    # frames refused while the cloth still moved (stamped before the robot settled at 10) do not count
    inputs.refused_stamps_ns = (5, 6, 7, 8, 9) + tuple(range(12, 12 + max_lost))
    waiting = planner.cycle(inputs, now_s=0.4)
    assert waiting.state == 'moving' and waiting.targets is None and planner.result is None, waiting
    inputs.refused_stamps_ns += (12 + max_lost,)
    lost = planner.cycle(inputs, now_s=0.5)
    assert lost.state == 'done' and planner.result == 'perception_lost'
    assert 'too_few_points' in lost.status['end_reason'] and f'{max_lost + 1} frames' in lost.status['end_reason']


def test_perception_status_counts_refused_frames_until_one_is_taken_and_keeps_a_sane_margin():
    inputs = PlannerInputs()
    inputs.note_perception_status({'body_clearance_margin_m': 0.006})
    assert inputs.body_margin == 0.006 and inputs.refused_stamps_ns == ()   # no frame stamp: no frame news
    for stamp in (1, 2, 3):
        inputs.note_perception_status({'stamp_ns': stamp, 'reason': 'too_few_points', 'last_error': '10 points'},
                                      kept=2)
    assert inputs.refused_stamps_ns == (2, 3) and inputs.last_refusal == 'too_few_points: 10 points'
    for margin in (float('nan'), -0.01, 'wide', None):
        inputs.note_perception_status({'body_clearance_margin_m': margin})
    assert inputs.body_margin == 0.006
    inputs.note_perception_status({'stamp_ns': 4, 'reason': ''})
    assert inputs.refused_stamps_ns == () and inputs.last_refusal == ''
    # the gap between the cloud's points, within the margin; a perception that reports none: all added
    inputs.note_perception_status({'body_clearance_margin_m': 0.0104, 'body_sample_gap_m': 0.0054})
    assert (inputs.body_margin, inputs.body_sample_gap) == (0.0104, 0.0054)
    inputs.note_perception_status({'body_clearance_margin_m': 0.004, 'body_sample_gap_m': 0.0054})
    assert inputs.body_sample_gap == 0.004
    inputs.note_perception_status({'body_clearance_margin_m': 0.0104, 'body_sample_gap_m': float('nan')})
    assert (inputs.body_margin, inputs.body_sample_gap) == (0.0104, 0.0)


def test_an_opening_stamped_on_another_clock_holds_with_the_reason():
    """A bag replayed without publish_clock and use_sim_time: frames keep their recorded stamps, days behind
    the planner's clock, and every target planned from them would be refused by the robot as too old."""
    planner, inputs, _ = _cycle_and_inputs()
    inputs.opening_received_s = inputs.body_received_s = inputs.grippers_received_s = 522_044.0
    result = planner.cycle(inputs, now_s=522_044.1)
    assert result.state == 'holding' and result.targets is None, result
    assert "s behind this node's clock" in result.reason and 'use_sim_time' in result.reason


def test_a_body_moving_fast_while_the_cloth_settles_is_followed_without_waiting_for_the_settling():
    planner, inputs, _ = _cycle_and_inputs()
    depth = planner.task.target_depth / 2            # the opening halfway down the body: the garment is on it
    grippers = np.array([[-1.0, 0.0, -depth], [1.0, 0.0, -depth]])
    inputs.grippers, inputs.opening = grippers, ring_through(grippers[None])[0]
    first = planner.cycle(inputs, now_s=0.1)
    assert first.state == 'moving' and first.targets is not None, first
    planner.published(first, now_s=0.1)
    body = np.asarray(inputs.body)
    second = 1_000_000_000

    def observed(k, shift_x, phase):
        """The k-th frame after the move (0.02 s apart), the body shifted by ``shift_x``."""
        stamp = 2 * second + k * second // 50
        inputs.body, inputs.body_stamp_ns = body + [shift_x, 0.0, 0.0], stamp
        inputs.opening_stamp_ns = inputs.grippers_stamp_ns = stamp
        inputs.opening_received_s = inputs.grippers_received_s = inputs.body_received_s = 2.0 + k / 50
        inputs.robot_motion = {'phase': phase, 'settled': phase == 'idle', 'stamp_ns': 2 * second,
                               'last_command_stamp_ns': first.stamp_ns}
        return planner.cycle(inputs, now_s=2.0 + k / 50)

    inputs.grippers = np.asarray(first.targets)
    still = observed(0, 0.0, 'settling')
    assert still.state == 'moving' and still.targets is None and 'settle' in still.status['waiting_for'], still
    assert observed(1, 0.0, 'settling').targets is None, 'a still body: the planned move waits for the settling'
    moves = [observed(k, 0.02 * (k - 1), 'settling') for k in range(2, 8)]     # 1 radius/s sideways
    follow = next((m for m in moves if m.targets is not None), None)
    assert follow is not None, [(m.state, m.reason) for m in moves]
    assert follow.step.follow and 'following the body' in follow.reason
    assert np.all(np.asarray(follow.targets)[:, 0] > inputs.grippers[:, 0]), 'the grippers go with the body'
    planner.published(follow, now_s=2.2)
    assert planner.settled_gate.arrival_only, 'a follow move waits for the arms only'
    assert planner.counts['follows'] == 1


def test_a_target_the_robot_never_reports_ends_the_episode_as_robot_unresponsive():
    """Lock-step: the robot echoes every target it receives (accepted or refused) in its motion status; one it
    has not echoed after command_ack_timeout_s never arrived, and holding for ever would only hide that."""
    planner, inputs, _ = _cycle_and_inputs()
    timeout = planner.limits.command_ack_timeout_s
    first = planner.cycle(inputs, now_s=0.1)
    assert first.targets is not None, first
    planner.published(first, now_s=0.1)
    inputs.opening_received_s = inputs.grippers_received_s = inputs.body_received_s = 0.1 + timeout
    waiting = planner.cycle(inputs, now_s=0.1 + timeout - 0.05)
    assert waiting.state in ('moving', 'holding') and planner.result is None, waiting
    ended = planner.cycle(inputs, now_s=0.1 + timeout + 0.05)
    assert ended.state == 'done' and planner.result == 'robot_unresponsive', ended
    assert 'has not reported the last target' in ended.status['end_reason']


def test_a_target_the_robot_reported_does_not_time_out_however_long_it_takes():
    planner, inputs, _ = _cycle_and_inputs()
    first = planner.cycle(inputs, now_s=0.1)
    planner.published(first, now_s=0.1)
    inputs.robot_motion = {'settled': False, 'phase': 'moving', 'stamp_ns': 5, 'last_command_stamp_ns': first.stamp_ns}
    late = 0.2 + 3 * planner.limits.command_ack_timeout_s
    inputs.opening_received_s = inputs.grippers_received_s = inputs.body_received_s = late
    result = planner.cycle(inputs, now_s=late)
    assert planner.result is None and result.state != 'done', result


def test_the_controller_gets_the_body_margin_with_its_sample_gap_apart():
    """perception's margin is the surface's error plus the gap between the cloud's points: the gap goes to
    the controller (and the guard) as the observation's sample_gap, the rest with the still body's clearance
    as its extra_clearance."""
    planner, inputs, _ = _cycle_and_inputs()
    seen = []
    act = planner.controller.act
    planner.controller.act = lambda obs: seen.append(obs) or act(obs)
    inputs.body_margin, inputs.body_sample_gap = 0.06, 0.04
    result = planner.cycle(inputs, now_s=0.1)
    assert result.state == 'moving' and result.targets is not None, result
    still = result.status['still_body_clearance']
    assert seen[-1].sample_gap == 0.04
    assert abs(seen[-1].extra_clearance - (0.02 + still)) < 1e-4
    base = planner.config['guard']['clearance'] * planner.task.scale
    assert abs(result.status['clearance'] - np.hypot(base + 0.02 + still, 0.04)) < 1e-3   # reported in the status
