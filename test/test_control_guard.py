"""Command guard rules (issue 7) and the property that neither the guard nor the MPC's safety filter ever
lets a rule violation through. Checked against a plain, loop-based reference of the rules."""
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from control_fixtures import RingPredictor, cylinder_cloud, head_task, ring_through
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.guard import CommandGuard, SafetyLimits, rule_violations, safe_mask
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import Observation

LIMITS = SafetyLimits(workspace_min=[-3, -3, -3], workspace_max=[3, 3, 3], delta_max=0.35, clearance=0.15,
                      gripper_distance_min=0.8, gripper_distance_max=2.4)
BODY = cylinder_cloud(radius=0.5)
CURRENT = np.array([[-1.0, 0.0, 0.5], [1.0, 0.0, 0.5]])


def reference_violations(limits, current, target, body):
    """Plain restatement of the rules: per gripper, with the path checked on 200 points along it."""
    found = set()
    if not (np.all(np.isfinite(target)) and np.all(np.isfinite(current))):
        return {'finite'}

    def nearest(point):
        return np.sqrt(((body - point) ** 2).sum(-1)).min()

    for g in range(2):
        if np.any(target[g] < limits.workspace_min) or np.any(target[g] > limits.workspace_max):
            found.add('workspace')
        if np.linalg.norm(target[g] - current[g]) > limits.delta_max:
            found.add('step')
        if nearest(target[g]) < limits.clearance:
            found.add('clearance')
        allowed = min(limits.clearance, nearest(current[g])) - 1e-9
        path = current[g] + np.linspace(0, 1, 200)[:, None] * (target[g] - current[g])
        if np.sqrt(((path[:, None] - body[None]) ** 2).sum(-1)).min() < allowed:
            found.add('clearance')
    spread = np.linalg.norm(target[0] - target[1])
    if not limits.gripper_distance_min <= spread <= limits.gripper_distance_max:
        found.add('gripper_distance')
    return found


def test_safe_target_passes():
    target = CURRENT + [[0, 0, -0.3], [0, 0, -0.3]]
    verdict = CommandGuard(LIMITS).check(CURRENT, target, BODY)
    assert verdict.ok and verdict.reasons == ()


@pytest.mark.parametrize('current, target, rule', [
    (CURRENT, CURRENT + [[0, 0, -0.5], [0, 0, 0]], 'step'),
    # gripper 0 comes down to 0.05 above the edge of the cylinder's top
    ([[-0.5, 0, 0.3], [1.5, 0, 0.3]], [[-0.5, 0, 0.05], [1.5, 0, 0.05]], 'clearance'),
    ([[-0.2, 0, 0.2], [1.8, 0, 0.2]], [[-0.2, -0.33, 0.05], [1.8, -0.33, 0.05]], None),
    (CURRENT, [[-1.0, 0, 3.2], [1.0, 0, 3.2]], 'workspace'),
    (CURRENT, CURRENT + [[-0.3, 0, 0], [0.3, 0, 0]], 'gripper_distance'),
])
def test_single_rules(current, target, rule):
    current, target = np.asarray(current, float), np.asarray(target, float)
    verdict = CommandGuard(LIMITS).check(current, target, BODY)
    assert set(verdict.violated) == reference_violations(LIMITS, current, target, BODY)
    assert len(verdict.reasons) == len(verdict.violated)
    if rule is not None:
        assert rule in verdict.violated


def test_path_through_the_clearance_zone_fails_even_with_clear_end_points():
    point_body = np.zeros((1, 3))
    current = np.array([[-0.17, 0, 0.1], [1.83, 0, 0.1]])
    target = np.array([[0.17, 0, 0.1], [2.17, 0, 0.1]])    # both ends 0.197 away, the middle 0.1
    verdict = CommandGuard(LIMITS).check(current, target, point_body)
    assert verdict.violated == ('clearance',)
    assert reference_violations(LIMITS, current, target, point_body) == {'clearance'}


def test_bad_input_fails_closed():
    guard = CommandGuard(LIMITS)
    target = CURRENT + [[0, 0, -0.3], [0, 0, -0.3]]
    assert guard.check(CURRENT, target, np.zeros((0, 3))).violated == ('clearance',)
    assert 'no valid body cloud' in guard.check(CURRENT, target, np.full((5, 3), np.nan)).reasons[0]
    nan_target = target.copy()
    nan_target[1, 2] = np.nan
    assert 'finite' in guard.check(CURRENT, nan_target, BODY).violated
    assert guard.check(CURRENT, np.zeros(5), BODY).violated == ('finite',)
    passed, verdict = guard.gate(CURRENT, nan_target, BODY)
    assert passed is None and not verdict


def test_gripper_already_too_close_may_only_move_away():
    close = np.array([[-0.6, 0.0, -0.5], [1.4, 0.0, -0.5]])     # gripper 0 only 0.1 from the side
    guard = CommandGuard(LIMITS)
    away = close + [[-0.3, 0, 0], [-0.3, 0, 0]]
    closer = close + [[0.05, 0, 0], [0.05, 0, 0]]
    assert guard.check(close, away, BODY).ok
    assert 'clearance' in guard.check(close, closer, BODY).violated


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 100_000), st.floats(0.05, 0.6), st.floats(0.0, 0.4))
def test_guard_agrees_with_reference(seed, delta_max, clearance):
    rng = np.random.default_rng(seed)
    limits = SafetyLimits([-2, -2, -2], [2, 2, 2], delta_max, clearance, 0.5, 2.5)
    body = rng.uniform(-1, 1, (int(rng.integers(1, 25)), 3))
    current = rng.uniform(-2, 2, (2, 3))
    target = current + rng.normal(0, delta_max, (2, 3))
    verdict = CommandGuard(limits).check(current, target, body)
    expected = reference_violations(limits, current, target, body)
    if verdict.ok:
        assert expected == set()          # never lets a violation through
    else:
        # Anything rejected breaks a rule (the sampled path may miss a graze the exact test sees).
        assert expected or set(verdict.violated) == {'clearance'}


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from(['mpc', 'mpc_centroid']))
def test_mpc_picks_pass_the_guard(seed, name):
    """Random states near the body: whatever the MPC's filter keeps and the MPC picks is safe."""
    rng = np.random.default_rng(seed)
    config = load_control_config(overrides={name: {'n_candidates': 64}})
    task = head_task()
    controller = make_controller(name, task, config, RingPredictor())
    controller.reset(seed)
    body = cylinder_cloud(radius=rng.uniform(0.3, 0.9), length=2.0, n_around=20, n_along=8)
    centre = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-1.5, 0.8)])
    angle = rng.uniform(0, np.pi)
    half = rng.uniform(0.5, 1.2) * np.array([np.cos(angle), np.sin(angle), 0.0])
    grippers = np.stack([centre - half, centre + half])
    obs = Observation(ring_through(grippers[None])[0], body, grippers)
    decision = controller.act(obs)
    limits = controller.bodies.get(body).limits
    if decision.targets is None:
        assert 'reason' in decision.info
        return
    assert CommandGuard(limits).check(grippers, decision.targets, body).ok
    assert reference_violations(limits, grippers, decision.targets, body) == set()


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000))
def test_filter_keeps_only_safe_candidates(seed):
    rng = np.random.default_rng(seed)
    body = rng.uniform(-1, 1, (15, 3))
    current = rng.uniform(-1.5, 1.5, (2, 3))
    candidates = current[None] + rng.normal(0, 0.25, (20, 2, 3))
    keep = safe_mask(LIMITS, current, candidates, body)
    for candidate, kept in zip(candidates, keep):
        if kept:
            assert reference_violations(LIMITS, current, candidate, body) == set()


def test_a_scene_can_allow_its_garment_a_wider_grasp_and_leave_the_other_guard_rules():
    """config/scenes/scarf_head.yaml sets task.gripper_distance_max 3.0 (an elastic scarf); the gown keeps
    control.yaml's 2.4, and every other guard rule stays control.yaml's."""
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.context import guard_config_for
    from garment_insertion_ros.control.evaluate import task_from_scene
    from garment_insertion_ros.sim.scene import load_scene
    guard = load_control_config()['guard']
    scarf = guard_config_for(guard, task_from_scene(load_scene('scarf_head'), 'scarf_head'))
    gown = guard_config_for(guard, task_from_scene(load_scene('gown_head'), 'gown_head'))
    assert scarf['gripper_distance_max'] == 3.0 and gown['gripper_distance_max'] == guard['gripper_distance_max'] == 2.4
    assert {k: v for k, v in scarf.items() if k != 'gripper_distance_max'} == \
        {k: v for k, v in guard.items() if k != 'gripper_distance_max'}
    # what the MPC filter, the episode guard and the mpc_node all build their limits with
    from garment_insertion_ros.control.context import task_safety_limits
    from garment_insertion_ros.control.task_parameters import scenario_task
    task = scenario_task('scarf_head')
    limits = task_safety_limits(guard, task, np.zeros((1, 3)))
    assert limits.gripper_distance_max == pytest.approx(3.0 * task.scale)
    assert limits.clearance == pytest.approx(guard['clearance'] * task.scale)


def test_a_sample_gap_composed_at_right_angles_keeps_the_clearance_from_the_sampled_surface():
    """A flat surface (z = 0) sampled on a square grid: every point of it lies within s / sqrt(2) of a
    sample. Grown by that gap at right angles, the guard accepts no target nearer the surface than the
    clearance, and it accepts more of them than with the gap added; without the gap it accepts some nearer."""
    spacing, clearance = 0.2, 0.15
    grid = np.arange(-2.0, 2.0 + 1e-9, spacing)
    body = np.stack(np.meshgrid(grid, grid, [0.0]), axis=-1).reshape(-1, 3)
    gap = spacing / np.sqrt(2)
    limits = replace(LIMITS, clearance=clearance, gripper_distance_min=0.0, gripper_distance_max=6.0)
    rng = np.random.default_rng(3)
    current = np.array([[-0.5, 0.0, 0.35], [0.5, 0.0, 0.35]])
    targets = current + rng.uniform([-0.2, -0.2, -0.3], [0.2, 0.2, 0.0], size=(2000, 2, 3))
    targets = targets[np.linalg.norm(targets - current, axis=-1).max(axis=1) <= limits.delta_max * 0.999]

    def accepted(grown):
        return ~rule_violations(grown, current, targets, body)['clearance']
    composed, added = accepted(limits.with_extra_clearance(0.0, gap)), accepted(limits.with_extra_clearance(gap))
    nearest_surface = targets[..., 2].min(axis=1)
    assert composed.any() and (nearest_surface[composed] >= clearance).all()
    assert (composed >= added).all() and composed.sum() > added.sum()
    assert (nearest_surface[accepted(limits)] < clearance).any()
    assert limits.with_extra_clearance(0.02, gap).clearance == pytest.approx(np.hypot(clearance + 0.02, gap))
    with pytest.raises(ValueError):
        limits.with_extra_clearance(0.0, float('nan'))
