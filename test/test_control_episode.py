"""The closed-loop episode runner, the success rule, the summary table and the Fig. 6 figure, on the
analytic fake world (no simulator needed)."""
import numpy as np
import pytest

from control_fixtures import FakeRingEnv, RingPredictor, cylinder_cloud, head_task, ring
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.episode import EpisodeRules, run_episode
from garment_insertion_ros.control.evaluate import markdown_table, summarise, trial_seed
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import Decision, ObservationLost
from garment_insertion_ros.control.success import SuccessRule

BODY = cylinder_cloud(radius=0.5)


@pytest.fixture(scope='module')
def config():
    return load_control_config(overrides={'mpc': {'n_candidates': 96}})


def test_success_rule_on_hand_made_openings(config):
    task = head_task(target_depth=1.5)
    rule = SuccessRule(task, BODY, config['success'])
    assert rule.assess(ring([0, 0, -1.5])).success                       # around, at the target
    above = rule.assess(ring([0, 0, 0.3]))
    assert above.coverage == 1.0 and not above.depth_reached and not above.success
    beside = rule.assess(ring([2.5, 0, -1.5]))
    assert beside.coverage == 0.0 and not beside.success and rule.failure_reason(beside) == 'step_budget'
    snagged = rule.assess(ring([0.9, 0, -0.3], radius=0.5))             # resting against the side
    assert snagged.touching and rule.failure_reason(snagged) == 'caught_on_body'


def test_perceived_depth_margin_asks_a_camera_for_a_deeper_opening(config):
    task = head_task(target_depth=1.5)
    section = dict(config['success'], perceived_depth_margin=0.1)
    rules = dict(config, success=section)
    just_deep_enough = ring([0, 0, -(1.5 - float(section['depth_tolerance']) + 0.05)])
    assert EpisodeRules(task, rules, BODY).assess(just_deep_enough).success
    assert not EpisodeRules(task, rules, BODY, perceived=True).assess(just_deep_enough).success
    assert EpisodeRules(task, rules, BODY, perceived=True).assess(ring([0, 0, -1.5])).success


def test_mpc_episode_succeeds_and_records(config):
    task = head_task()
    controller = make_controller('mpc', task, config, RingPredictor())
    result = run_episode(FakeRingEnv(), controller, task, config, seed=3, record=True)
    assert result.success and result.failure == ''
    assert len(result.openings) == result.moves + 1 and len(result.decision_ms) == result.steps
    # The fake world moves the ring exactly as RingPredictor predicts: the model error is recorded, and 0.
    assert len(result.prediction_errors) == result.moves and max(result.prediction_errors) < 1e-9
    visual = run_episode(FakeRingEnv(), make_controller('visual_feedback', task, config), task, config, seed=3)
    assert visual.prediction_errors == []                  # no model, no model error


def test_an_observer_lost_mid_episode_ends_it_with_its_moves_and_clearances(config):
    """perception_lost after some moves keeps what those moves did (moves, the nearest the grippers came)."""
    from garment_insertion_ros.control.episode import observe_ground_truth
    task = head_task()
    calls = []

    def observe(env):
        calls.append(1)
        if len(calls) > 3:
            raise ObservationLost('perception found no opening in 6 frames in a row (several_holes 6)')
        return observe_ground_truth(env)

    controller = make_controller('mpc', task, config, RingPredictor())
    result = run_episode(FakeRingEnv(), controller, task, config, seed=3, observe=observe)
    assert not result.success and result.failure == 'perception_lost'
    assert result.moves == 3 and np.isfinite(result.min_clearance)
    assert 'several_holes' in result.detail


def test_blowup_ends_the_episode(config):
    task = head_task()
    controller = make_controller('mpc', task, config, RingPredictor())
    result = run_episode(FakeRingEnv(blowup_after=2), controller, task, config, seed=3)
    assert not result.success and result.failure == 'blowup' and result.moves == 2


@pytest.mark.parametrize('strain, near_body, failure', [(0.2, True, 'caught_on_body'), (0.2, False, 'overstretched'),
                                                        (5.0, True, 'blowup')])
def test_strain_limit_failures_are_told_apart(config, strain, near_body, failure):
    task = head_task()
    env = FakeRingEnv(blowup_after=1, strain=strain)
    if near_body:   # start with the ring resting against the cylinder's side
        env.start_offset = (1.3, 0.0)
        env.start_height = -0.5
    controller = make_controller('mpc', task, config, RingPredictor())
    result = run_episode(env, controller, task, config, seed=3)
    assert result.failure == failure, result.detail


def test_unsafe_target_is_not_executed(config):
    task = head_task()

    class Reckless:
        def reset(self, seed=None):
            pass

        def act(self, obs):
            return Decision(obs.grippers + [[0, 0, -1.0], [0, 0, -1.0]])    # a 1.0 jump > delta_max

    env = FakeRingEnv()
    result = run_episode(env, Reckless(), task, config, seed=0)
    assert result.failure == 'unsafe' and env.moves == 0 and 'delta_max' in result.detail


def test_holding_controller_stops_after_max_holds(config):
    task = head_task()

    class Holder:
        def reset(self, seed=None):
            pass

        def act(self, obs):
            return Decision(None, {'reason': 'testing'})

    result = run_episode(FakeRingEnv(), Holder(), task, config, seed=0)
    assert result.steps == config['evaluation']['max_consecutive_holds'] and 'testing' in result.detail
    assert result.failure in ('step_budget', 'caught_on_body')


def test_same_start_for_every_controller_and_summary(config, tmp_path):
    assert trial_seed(0, 'scarf_head', 3) == trial_seed(0, 'scarf_head', 3) != trial_seed(0, 'scarf_head', 4)
    task = head_task()
    rows = []
    for name in ('mpc', 'visual_feedback'):
        for trial in range(2):
            env = FakeRingEnv()
            controller = make_controller(name, task, config, RingPredictor())
            result = run_episode(env, controller, task, config, seed=trial_seed(0, 'fake', trial), record=True)
            rows.append({'scenario': 'fake', 'controller': name, 'trial': trial, 'success': result.success,
                         'failure': result.failure, 'steps': result.steps, 'decision_ms': result.decision_ms,
                         'trajectory': {'openings': np.asarray(result.openings),
                                        'grippers': np.asarray(result.grippers), 'body': BODY,
                                        'axis_direction': task.axis_direction}})
    summary = summarise(rows)
    assert [(r['controller'], r['trials']) for r in summary] == [('mpc', 2), ('visual_feedback', 2)]
    assert summary[0]['successes'] == sum(r['success'] for r in rows[:2])
    table = markdown_table(summary, ['mpc', 'visual_feedback'], command='garment-insertion evaluate-control')
    assert '| mpc | ' in table and 'failure reasons' in table
    from garment_insertion_ros.control.figures import trajectory_figure
    path = trajectory_figure([r for r in rows if r['trial'] == 0], 'fake', str(tmp_path / 'fig.png'))
    assert (tmp_path / 'fig.png').stat().st_size > 10_000


def test_model_runs_repeat_only_the_model_based_controllers_per_checkpoint():
    from garment_insertion_ros.control.evaluate import model_runs
    assert model_runs(['mpc', 'visual_feedback'], [None]) == [('mpc', 'mpc', None),
                                                               ('visual_feedback', 'visual_feedback', None)]
    runs = model_runs(['mpc', 'mpc_centroid', 'visual_feedback'], ['a/one.pt', 'b/two.pt'])
    assert [label for label, _, _ in runs] == ['mpc (one)', 'mpc (two)', 'mpc_centroid (one)', 'mpc_centroid (two)',
                                               'visual_feedback']
    with pytest.raises(ValueError, match='distinct file names'):
        model_runs(['mpc'], ['a/argcn.pt', 'b/argcn.pt'])


def test_perceived_coverage_margin_asks_a_camera_for_more_of_the_cross_section(config):
    """A ring slid sideways encloses less and less of the cross-section: where it encloses the threshold but
    not the threshold plus the margin, the ground truth's rule calls it a success and a camera's does not."""
    task = head_task(target_depth=1.5)
    section = dict(config['success'], perceived_coverage_margin=0.03, perceived_depth_margin=0.0,
                   perceived_opening_inset=0.0)
    rules = dict(config, success=section)
    truth, camera = EpisodeRules(task, rules, BODY), EpisodeRules(task, rules, BODY, perceived=True)
    threshold = float(section['coverage_threshold'])
    between = [ring([shift, 0, -1.5]) for shift in np.linspace(0.0, 0.6, 121)
               if threshold <= truth.assess(ring([shift, 0, -1.5])).coverage < threshold + 0.03]
    assert between
    assert all(truth.assess(r).success and not camera.assess(r).success for r in between)
    assert camera.assess(ring([0, 0, -1.5])).success


def test_perceived_opening_inset_asks_a_camera_for_room_round_the_cross_section(config):
    """A camera's opening may lie outside the true one: counting only the cross-section the inset inside it,
    an opening snug round the body (radius 0.52 round 0.5) is a success from the ground truth and not from a
    camera, and a loose one (0.8) from both."""
    task = head_task(target_depth=1.5)
    section = dict(config['success'], perceived_opening_inset=0.05, perceived_coverage_margin=0.0,
                   perceived_depth_margin=0.0)
    rules = dict(config, success=section)
    truth, camera = EpisodeRules(task, rules, BODY), EpisodeRules(task, rules, BODY, perceived=True)
    snug, loose = ring([0, 0, -1.5], radius=0.52), ring([0, 0, -1.5], radius=0.8)
    assert truth.assess(snug).success and not camera.assess(snug).success
    assert camera.assess(loose).success and camera.assess(loose).coverage == truth.assess(loose).coverage
