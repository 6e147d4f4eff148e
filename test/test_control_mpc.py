"""MPC and baseline controllers in an analytic fake world (control_fixtures): the closed loop logic works
and the model matters. The real-checkpoint closed loop is in test_control_closed_loop.py."""
import numpy as np
import pytest

from control_fixtures import (RingPredictor, ZeroDisplacementPredictor, cylinder_cloud, head_task,
                              run_fake_episode, start_observation)
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import CONTROLLER_NAMES, Decision, Observation
from garment_insertion_ros.control.success import SuccessRule

BODY = cylinder_cloud(radius=0.5)


@pytest.fixture(scope='module')
def config():
    # The paper's method (one batch of random shooting, no tightness term) unless a test asks for more.
    return load_control_config(overrides={'mpc': {'n_candidates': 128, 'optimiser': 'random', 'margin_weight': 0.0},
                                          'mpc_centroid': {'n_candidates': 128}})


@pytest.fixture(scope='module')
def task_and_rule(config):
    task = head_task(target_depth=1.5)
    return task, SuccessRule(task, BODY, config['success'])


def test_make_controller_builds_every_name(config, task_and_rule):
    task, _ = task_and_rule
    for name in CONTROLLER_NAMES:
        controller = make_controller(name, task, config, RingPredictor())
        controller.reset(0)
        decision = controller.act(start_observation(BODY))
        assert isinstance(decision, Decision) and decision.targets is not None and decision.targets.shape == (2, 3)
    with pytest.raises(ValueError):
        make_controller('nope', task, config, RingPredictor())
    with pytest.raises(ValueError):
        make_controller('mpc', task, config, None)


def test_mpc_uses_one_batched_prediction_and_reports_timings(config, task_and_rule):
    task, _ = task_and_rule
    predictor = RingPredictor()
    controller = make_controller('mpc', task, config, predictor)
    controller.reset(1)
    decision = controller.act(start_observation(BODY))
    assert predictor.calls == 1
    assert decision.info['n_safe'] <= decision.info['n_candidates'] == 128
    assert set(decision.info['timings']) >= {'sampling_ms', 'filtering_ms', 'prediction_ms', 'cost_ms', 'argmin_ms'}
    steps = np.linalg.norm(decision.targets - start_observation(BODY).grippers, axis=-1)
    np.testing.assert_allclose(steps, 0.3)


def test_mpc_is_seeded(config, task_and_rule):
    task, _ = task_and_rule
    picks = []
    for _ in range(2):
        controller = make_controller('mpc', task, config, RingPredictor())
        controller.reset(7)
        picks.append(controller.act(start_observation(BODY)).targets)
    np.testing.assert_array_equal(picks[0], picks[1])


def test_mpc_holds_when_no_candidate_is_safe(config, task_and_rule):
    task, _ = task_and_rule
    grippers = np.array([[-1.0, 0.0, -0.5], [1.0, 0.0, -0.5]])
    engulfing = np.concatenate([BODY, cylinder_cloud(radius=1.0, top=0.5, length=2.0)])  # grippers on its wall
    controller = make_controller('mpc', task, config, RingPredictor())
    decision = controller.act(Observation(start_observation(BODY).opening, engulfing, grippers))
    assert decision.targets is None and 'clearance' in decision.info['reason']


def test_mpc_holds_on_non_finite_predictions(config, task_and_rule):
    task, _ = task_and_rule

    class Exploding:
        def predict(self, opening, body, grippers, targets):
            return np.full((len(targets),) + opening.shape, np.nan)

    decision = make_controller('mpc', task, config, Exploding()).act(start_observation(BODY))
    assert decision.targets is None and 'finite' in decision.info['reason']


def test_mpc_inserts_in_fake_world_and_useless_model_does_worse(config, task_and_rule):
    task, rule = task_and_rule
    offsets = [(0.8, 0.3), (-0.6, 0.7), (0.2, -0.9)]
    with_model = [run_fake_episode(make_controller('mpc', task, config, RingPredictor()), BODY, task, rule, o, s)
                  for s, o in enumerate(offsets)]
    useless = [run_fake_episode(make_controller('mpc', task, config, ZeroDisplacementPredictor()), BODY, task,
                                rule, o, s) for s, o in enumerate(offsets)]
    assert all(success for success, _ in with_model)
    assert sum(success for success, _ in useless) < len(offsets)


def test_visual_feedback_aligns_then_descends(config, task_and_rule):
    task, rule = task_and_rule
    controller = make_controller('visual_feedback', task, config)
    controller.reset()
    obs = start_observation(BODY, offset=(0.8, 0.3))
    first = controller.act(obs)
    assert first.info['phase'] == 'align'
    np.testing.assert_allclose(first.targets[:, 2], obs.grippers[:, 2])      # in-plane move only
    assert np.linalg.norm(first.targets.mean(axis=0)[:2]) < np.linalg.norm(obs.grippers.mean(axis=0)[:2])
    second = controller.act(Observation(start_observation(BODY, offset=first.targets.mean(axis=0)[:2]).opening,
                                        BODY, first.targets))
    assert second.info['phase'] == 'descend' and second.info['coverage'] >= 0.9
    np.testing.assert_allclose((second.targets - first.targets)[:, :2], 0, atol=1e-12)   # straight down
    assert np.all(second.targets[:, 2] < first.targets[:, 2])


def test_visual_feedback_succeeds_from_a_centred_start(config, task_and_rule):
    task, rule = task_and_rule
    controller = make_controller('visual_feedback', task, config)
    success, _ = run_fake_episode(controller, BODY, task, rule, offset=(0.05, 0.05))
    assert success and controller.phase == 'descend'


def test_visual_feedback_threshold_is_per_task(config):
    from garment_insertion_ros.control.baselines import coverage_threshold_for
    section = {'coverage_threshold': {'default': 0.9, 'scarf_head': 0.6}}
    assert coverage_threshold_for(section, 'scarf_head') == 0.6
    assert coverage_threshold_for(section, 'other') == 0.9


def test_two_step_horizon_executes_the_first_step_with_the_cheapest_safe_continuation(config, task_and_rule):
    from garment_insertion_ros.control.costs import coverage_total_cost
    from garment_insertion_ros.control.guard import CommandGuard

    task, _ = task_and_rule
    overrides = {'mpc': dict(config['mpc'], horizon=2, horizon_branches=5, second_step_candidates=16)}
    two_step = dict(config, **overrides)

    class Recording(RingPredictor):
        def __init__(self):
            self.log = []

        def predict(self, opening, body, grippers, targets):
            out = super().predict(opening, body, grippers, targets)
            self.log.append((np.array(grippers), np.array(targets), out))
            return out

    predictor = Recording()
    controller = make_controller('mpc', task, two_step, predictor)
    controller.reset(3)
    obs = start_observation(BODY)
    decision = controller.act(obs)
    firsts, branches = predictor.log[0][1], predictor.log[1:]
    assert len(branches) == 5 and all(len(targets) <= 16 for _, targets, _ in branches)
    context = controller.bodies.get(BODY)
    one_step = coverage_total_cost(predictor.log[0][2], context.cross_section, task.target_depth,
                                   controller.weight).total
    # The branches follow the five cheapest first steps, each from that step's own gripper positions ...
    cheapest = firsts[np.argsort(one_step)[:5]]
    np.testing.assert_array_equal(np.stack([grippers for grippers, _, _ in branches]), cheapest)
    # ... every second step is safe from there, and the executed first step leads to the cheapest of them.
    for grippers, targets, _ in branches:
        assert all(CommandGuard(context.limits).check(grippers, t, BODY).ok for t in targets)
    best_after = [coverage_total_cost(out, context.cross_section, task.target_depth, controller.weight).total.min()
                  for _, _, out in branches]
    np.testing.assert_array_equal(decision.targets, cheapest[int(np.argmin(best_after))])
    assert decision.info['lookahead_cost'] == pytest.approx(min(best_after))


def test_only_horizons_one_and_two_are_accepted(config, task_and_rule):
    task, _ = task_and_rule
    with pytest.raises(ValueError, match='horizon'):
        make_controller('mpc', task, dict(config, mpc=dict(config['mpc'], horizon=3)), RingPredictor())


def test_cem_draws_later_rounds_around_the_best_and_keeps_every_rule(config, task_and_rule):
    from garment_insertion_ros.control.guard import CommandGuard

    task, rule = task_and_rule
    cem = dict(config, mpc=dict(config['mpc'], optimiser='cem', cem_rounds=3, cem_elite=0.1))

    class Recording(RingPredictor):
        def __init__(self):
            self.batches = []

        def predict(self, opening, body, grippers, targets):
            self.batches.append(np.array(targets))
            return super().predict(opening, body, grippers, targets)

    predictor = Recording()
    controller = make_controller('mpc', task, cem, predictor)
    controller.reset(4)
    obs = start_observation(BODY)
    decision = controller.act(obs)
    assert len(predictor.batches) == 3 and decision.info['n_safe'] == sum(len(b) for b in predictor.batches)
    assert decision.info['n_candidates'] == 128
    every = np.concatenate(predictor.batches)
    np.testing.assert_allclose(np.linalg.norm(every - obs.grippers, axis=-1), 0.3)
    guard = CommandGuard(controller.bodies.get(BODY).limits)
    assert all(guard.check(obs.grippers, t, BODY).ok for t in every)
    # later rounds gather around the first round's best: their directions spread less
    spread = [np.linalg.norm((b - obs.grippers).std(axis=0)) for b in predictor.batches]
    assert spread[2] < spread[0]
    assert any(np.array_equal(decision.targets, t) for t in every)
    successes = [run_fake_episode(make_controller('mpc', task, cem, RingPredictor()), BODY, task, rule, o, s)[0]
                 for s, o in enumerate([(0.8, 0.3), (-0.6, 0.7)])]
    assert all(successes)
    with pytest.raises(ValueError, match='optimiser'):
        make_controller('mpc', task, dict(config, mpc=dict(config['mpc'], optimiser='annealing')), RingPredictor())


def test_margin_weight_adds_the_tightness_of_each_prediction_to_its_cost(config, task_and_rule):
    from garment_insertion_ros.control.costs import coverage_total_cost, tightness_cost

    task, _ = task_and_rule
    tight = dict(config, mpc=dict(config['mpc'], margin_weight=2.0, margin=0.4))

    class Recording(RingPredictor):
        def predict(self, opening, body, grippers, targets):
            self.last = (np.array(targets), super().predict(opening, body, grippers, targets))
            return self.last[1]

    predictor = Recording()
    controller = make_controller('mpc', task, tight, predictor)
    controller.reset(2)
    decision = controller.act(start_observation(BODY, offset=(0.3, 0.1)))
    targets, predicted = predictor.last
    section = controller.bodies.get(BODY).cross_section
    expected = (coverage_total_cost(predicted, section, task.target_depth, controller.weight).total
                + 2.0 * tightness_cost(predicted, section, 0.4))
    best = int(np.argmin(expected))
    np.testing.assert_array_equal(decision.targets, targets[best])
    assert decision.info['cost'] == pytest.approx(expected[best])
