"""A person who moves: the motion rules (hold, retreat, resume, clearance grown by the body's speed), planning
in the body's frame, and the episode rules that apply them, on the analytic fake world and in PyBullet."""
import numpy as np
import pytest

from control_fixtures import FakeRingEnv, RingPredictor, cylinder_cloud, head_task, ring_through
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.episode import EpisodeRules, run_episode
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.interface import Decision, Observation
from garment_insertion_ros.control.motion import BodyState, MotionLimits, MotionRules

BODY = cylinder_cloud(radius=0.5)
LIMITS = MotionLimits(max_body_speed=0.25, resume_speed=0.1, still_time_s=0.5, withdraw_speed=0.15,
                      reaction_time_s=0.5, retreat_step=0.3)


def translation(offset):
    matrix = np.eye(4)
    matrix[:3, 3] = offset
    return matrix


def rotation_z(angle):
    matrix = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    matrix[:2, :2] = [[c, -s], [s, c]]
    return matrix


@pytest.fixture(scope='module')
def config():
    return load_control_config(overrides={'mpc': {'n_candidates': 96}})


def test_body_state_frames_and_point_speeds():
    state = BodyState(rotation_z(0.3) @ translation([0.2, 0.0, 0.1]), linear=[0.1, 0, 0], angular=[0, 0, 1.0],
                      centre=[0, 0, 0])
    points = np.random.default_rng(0).normal(size=(20, 3))
    np.testing.assert_allclose(state.to_body_frame(state.from_body_frame(points)), points, atol=1e-12)
    # A point 2 from the centre on the spin axis' perpendicular moves at |v + w x r|.
    assert state.max_speed([[0, 2.0, 0]]) == pytest.approx(np.linalg.norm([0.1 - 2.0, 0, 0]))
    with pytest.raises(ValueError):
        BodyState(np.full((4, 4), np.nan))


def test_motion_rules_hold_while_fast_resume_after_still_time_and_retreat_on_withdraw():
    rules = MotionRules(LIMITS, axis_direction=[0, 0, -1])
    still = BodyState()
    assert rules.assess(still, BODY, 0.0).action == 'proceed'
    sideways = BodyState(linear=[0.4, 0, 0])
    verdict = rules.assess(sideways, BODY, 1.0)
    assert verdict.action == 'hold' and 'max_body_speed' in verdict.reason
    assert verdict.extra_clearance == pytest.approx(0.4 * LIMITS.reaction_time_s)
    assert rules.assess(BodyState(linear=[0.05, 0, 0]), BODY, 1.2).action == 'hold', 'not still long enough yet'
    assert rules.assess(BodyState(linear=[0.05, 0, 0]), BODY, 1.8).action == 'proceed'
    # Insertion goes along -z: a body moving down (+axis) leaves the opening behind it: back out (up).
    down = BodyState(linear=[0, 0, -0.2])
    verdict = rules.assess(down, BODY, 2.0)
    assert verdict.action == 'retreat' and verdict.withdraw_rate == pytest.approx(0.2)
    grippers = np.array([[-1.0, 0, 1.0], [1.0, 0, 1.0]])
    np.testing.assert_allclose(rules.retreat_targets(down, grippers), grippers + [0, 0, LIMITS.retreat_step])
    assert rules.assess(BodyState(), BODY, 2.1).action == 'hold', 'after a retreat: wait for the body to be still'
    assert rules.assess(None, BODY, 0.0).action == 'proceed', 'no body state: the static case'


def test_follow_targets_keep_the_grippers_where_they_were_on_the_body_within_bounds():
    limits = MotionLimits(max_body_speed=0.25, resume_speed=0.1, still_time_s=0.5, withdraw_speed=0.15,
                          reaction_time_s=0.5, retreat_step=0.3, follow_max=0.5, follow_min_step=0.03)
    rules = MotionRules(limits, axis_direction=[0, 0, -1])
    grippers = np.array([[-1.0, 0, -0.5], [1.0, 0, -0.5]])

    def follow(state, at):
        targets = rules.follow_targets(state, at, BODY)
        return None if targets is None else targets[0]
    assert rules.assess(BodyState(linear=[0.4, 0, 0]), BODY, 0.0).action == 'hold'
    assert follow(BodyState(linear=[0.4, 0, 0]), grippers) is None, 'the hold begins: the anchor'
    stepped = BodyState(translation([0.1, 0, 0]), linear=[0.4, 0, 0])
    targets, kept = rules.follow_targets(stepped, grippers, BODY)
    np.testing.assert_allclose(targets, grippers + [0.1, 0, 0], atol=1e-12)
    assert kept == pytest.approx(0.5, abs=0.02), 'the grippers\' distance to the body when the hold began'
    assert follow(BodyState(translation([0.02, 0, 0]), linear=[0.4, 0, 0]), grippers) is None, \
        'under follow_min_step: no move'
    # a turn about the body's axis carries the grippers round with it, the grasp's span kept
    turned = BodyState(rotation_z(0.1), angular=[0, 0, 1.0])
    targets = follow(turned, grippers)
    np.testing.assert_allclose(targets, turned.from_body_frame(grippers), atol=1e-12)
    assert np.linalg.norm(targets[1] - targets[0]) == pytest.approx(2.0)
    # one move at most retreat_step, and no farther than follow_max from where the hold began
    far = BodyState(translation([2.0, 0, 0]), linear=[0.4, 0, 0])
    np.testing.assert_allclose(follow(far, grippers), grippers + [0.3, 0, 0], atol=1e-12)
    np.testing.assert_allclose(follow(far, grippers + [0.3, 0, 0]), grippers + [0.5, 0, 0], atol=1e-12)
    assert follow(far, grippers + [0.5, 0, 0]) is None, 'followed as far as follow_max'
    # planning resumes: the next hold anchors afresh
    assert rules.assess(BodyState(), BODY, 10.0).action == 'hold'
    assert rules.assess(BodyState(), BODY, 10.6).action == 'proceed'
    assert follow(far, grippers) is None
    off = MotionRules(LIMITS, axis_direction=[0, 0, -1])     # follow_max 0: hold still
    assert off.follow_targets(BodyState(), grippers, BODY) is None
    assert off.follow_targets(stepped, grippers, BODY) is None


def test_holding_for_a_fast_body_moves_the_grippers_with_it_only_while_the_garment_is_on_it(config):
    """A person who steps sideways with the opening around them: the robot holds (no new decision) but its
    grippers go with the body, guard-checked; with the opening still above the body it holds still."""
    task = head_task()
    rules = EpisodeRules(task, config, BODY)
    grippers = _world((0.0, 0.0), height=-task.target_depth / 2)     # the ring halfway down the cylinder
    opening = ring_through(grippers[None])[0]
    fast = BodyState(linear=[1.0, 0, 0])
    assert rules.next_step(Observation(opening, BODY, grippers), fast, 0.0).kind == 'wait', 'the hold begins'
    moved = BodyState(translation([0.1, 0, 0]), linear=[1.0, 0, 0])
    step = rules.next_step(Observation(opening + [0.05, 0, 0], moved.from_body_frame(BODY), grippers), moved, 0.1)
    assert step.kind == 'move' and step.follow and 'following the body' in step.reason
    np.testing.assert_allclose(step.targets, grippers + [0.1, 0, 0], atol=1e-12)
    rules.executed(step)
    assert rules.follows == 1 and rules.moves == 0 and rules.decisions == 0
    # a body that came within the clearance by itself (a nod towards a gripper) is still followed: the move
    # keeps that distance, where holding still would let it come nearer; a move nearer than it is refused
    close = EpisodeRules(task, config, BODY)
    near = np.array([[-0.6, 0.0, -task.target_depth / 2], [0.6, 0.0, -task.target_depth / 2]])  # 0.1 < 0.15 away
    ring = ring_through(near[None])[0]
    assert close.next_step(Observation(ring, BODY, near), fast, 0.0).kind == 'wait'
    followed = close.next_step(Observation(ring, moved.from_body_frame(BODY), near), moved, 0.1)
    assert followed.kind == 'move' and followed.follow
    squeezed_body = moved.from_body_frame(BODY) * [1.1, 1.1, 1.0]       # wider than the rigid follow allows for
    refused = close.next_step(Observation(ring, squeezed_body, near), moved, 0.2)
    assert refused.kind == 'wait' and 'following the body breaks a guard rule' in refused.reason
    above = EpisodeRules(task, config, BODY)
    high = _world((0.0, 0.0), height=1.5)
    ring = ring_through(high[None])[0]
    assert above.next_step(Observation(ring, BODY, high), fast, 0.0).kind == 'wait'
    assert above.next_step(Observation(ring, moved.from_body_frame(BODY), high), moved, 0.1).kind == 'wait'


def test_a_follow_move_that_lags_the_body_is_sent_when_it_takes_the_grippers_away_from_it(config):
    """A body that moved towards a gripper faster than one follow move goes (retreat_step): the move towards
    the gripper's place leaves it nearer than when the hold began, but farther than it is now. Held still
    instead, the person would drag the garment (and push into the gripper)."""
    task = head_task()
    slow_follow = dict(config, motion=dict(config['motion'], retreat_step=0.05))
    rules = EpisodeRules(task, slow_follow, BODY)
    near = np.array([[-0.6, 0.0, -task.target_depth / 2], [0.6, 0.0, -task.target_depth / 2]])  # 0.1 away
    ring = ring_through(near[None])[0]
    fast = BodyState(linear=[1.0, 0, 0])
    assert rules.next_step(Observation(ring, BODY, near), fast, 0.0).kind == 'wait', 'the hold begins'
    towards = BodyState(translation([0.09, 0, 0]), linear=[1.0, 0, 0])   # 0.01 from the right gripper now
    step = rules.next_step(Observation(ring, towards.from_body_frame(BODY), near), towards, 0.1)
    assert step.kind == 'move' and step.follow, step.reason
    np.testing.assert_allclose(step.targets, near + [0.05, 0, 0], atol=1e-12)
    # a follow move that would take a gripper nearer than it is now is still refused
    squeezed_body = towards.from_body_frame(BODY) * [1.1, 1.1, 1.0]
    refused = rules.next_step(Observation(ring, squeezed_body, near), towards, 0.2)
    assert refused.kind == 'wait' and 'following the body breaks a guard rule' in refused.reason


def test_a_follow_move_over_the_body_clouds_points_is_not_refused_for_passing_nearer_than_its_ends(config):
    """The grippers' place lies between two of the body cloud's points and the straight path to it passes over
    one: nearer to the cloud than either end, though the body's surface is no nearer (a person stepping back
    under the scarf, through the nodes)."""
    task = head_task()
    sparse = cylinder_cloud(radius=0.5, n_around=24)         # points 15 degrees apart round the side
    rows = np.linspace(0.0, -2.5, 16)
    height = rows[np.argmin(np.abs(rows + task.target_depth / 2))]
    half = np.deg2rad(7.5)
    start = np.array([[-0.6 * np.cos(half), -0.6 * np.sin(half), height], [0.6 * np.cos(half), 0.6 * np.sin(half), height]])
    rules = EpisodeRules(task, config, sparse)
    ring = ring_through(start[None])[0]
    fast = BodyState(linear=[0, 1.0, 0])
    assert rules.next_step(Observation(ring, sparse, start), fast, 0.0).kind == 'wait', 'the hold begins'
    shift = 2 * 0.6 * np.sin(half)        # the body moved along y: the grippers now sit 7.5 degrees the other side
    moved = BodyState(translation([0, shift, 0]), linear=[0, 1.0, 0])
    step = rules.next_step(Observation(ring, moved.from_body_frame(sparse), start), moved, 0.1)
    assert step.kind == 'move' and step.follow, step.reason
    np.testing.assert_allclose(step.targets, start + [0, shift, 0], atol=1e-12)


def _world(offset_xy, height=0.8, theta=0.0):
    centre = np.array([offset_xy[0], offset_xy[1], height])
    direction = np.array([np.cos(theta), np.sin(theta), 0.0])
    return np.array([centre - direction, centre + direction])


def test_the_controller_plans_in_the_body_frame_so_the_task_moves_with_the_body(config):
    """A body shifted sideways: the controller is asked with everything expressed in the captured body's
    frame, and its target comes back into the world (it aims at the moved body, not at where it was)."""
    task = head_task()
    rules = EpisodeRules(task, config, BODY)
    shift = translation([0.6, 0.0, 0.0])
    state = BodyState(shift)
    grippers = _world((0.6, 0.0))
    moved_body = state.from_body_frame(BODY)
    obs = Observation(ring_through(grippers[None])[0], moved_body, grippers)
    step = rules.next_step(obs, state, 0.0)
    assert step.kind == 'decide'
    np.testing.assert_allclose(step.observation.grippers, grippers - [0.6, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(step.observation.body, BODY)   # the captured cloud: the controller's cache holds
    down = Decision(step.observation.grippers + [0, 0, -0.3])
    move = rules.review(obs, down, step, state)
    assert move.kind == 'move'
    np.testing.assert_allclose(move.targets, grippers + [0, 0, -0.3], atol=1e-12)
    # Success is judged in the body frame: a ring around the moved body at the target depth succeeds.
    around = ring_through(_world((0.6, 0.0), height=-task.target_depth)[None])[0]
    assert rules.assess(around, state).success and not rules.assess(around, None).success


def test_a_fast_body_grows_the_clearance_of_the_guard_and_of_the_controllers_filter(config):
    task = head_task()
    rules = EpisodeRules(task, config, BODY)
    grippers = np.array([[-0.45, 0.0, 0.4], [0.45, 0.0, 0.4]])   # above the cylinder's cap (z = 0)
    obs = Observation(ring_through(grippers[None])[0], BODY, grippers)
    slow = BodyState(linear=[0.2, 0, 0])    # under max_body_speed: proceed, with a bigger clearance
    step = rules.next_step(obs, slow, 0.0)
    assert step.kind == 'decide'
    extra = 0.2 * config['motion']['reaction_time_s']
    assert step.observation.extra_clearance == pytest.approx(extra)
    # Down to 0.2 above the cap: clear by the guard's clearance (0.15), not by 0.15 + 0.1.
    down = Decision(grippers + [0, 0, -0.2])
    assert rules.guard(BODY).check(grippers, down.targets, BODY).ok
    refused = rules.review(obs, down, step, slow)
    assert refused.kind == 'wait' and 'clearance 0.25' in refused.reason
    # The controllers' own safety filter sees the same grown clearance (their body context).
    from garment_insertion_ros.control.context import BodyContextCache
    cache = BodyContextCache(task, config['guard'])
    assert cache.get(BODY, extra).limits.clearance == pytest.approx(cache.get(BODY).limits.clearance + extra)


def test_episode_waits_for_a_fast_body_and_ends_as_body_moving_when_it_never_stops(config):
    task = head_task()
    rules = EpisodeRules(task, dict(config, motion=dict(config['motion'], max_hold_s=1.0)), BODY)
    grippers = _world((0.8, 0.3))
    obs = Observation(ring_through(grippers[None])[0], BODY, grippers)
    fast = BodyState(linear=[1.0, 0, 0])
    assert rules.next_step(obs, fast, 0.0).kind == 'wait'
    assert rules.next_step(obs, fast, 0.9).kind == 'wait'
    end = rules.next_step(obs, fast, 1.1)
    assert end.kind == 'end' and end.failure == 'body_moving' and rules.decisions == 0


def test_holds_and_guard_refusals_end_the_episode_after_max_consecutive_holds(config):
    task = head_task()
    rules = EpisodeRules(task, config, BODY)
    grippers = _world((0.8, 0.3))
    obs = Observation(ring_through(grippers[None])[0], BODY, grippers)
    for index in range(config['evaluation']['max_consecutive_holds']):
        step = rules.next_step(obs, None, 0.0)
        outcome = rules.review(obs, Decision(grippers + [0, 0, -1.0]), step)   # too far: the guard refuses
    assert outcome.kind == 'end' and outcome.failure == 'unsafe' and 'delta_max' in outcome.reason
    assert rules.guard_rejections == rules.decisions == config['evaluation']['max_consecutive_holds']


def test_robot_refusals_in_a_row_end_the_episode_as_robot_refused(config):
    rules = EpisodeRules(head_task(), config, BODY)
    for _ in range(config['evaluation']['max_consecutive_holds'] - 1):
        assert rules.robot_refused('unreachable').kind == 'wait'
    rules.robot_accepted()
    assert rules.robot_refused('unreachable').kind == 'wait', 'an accepted target ends the run of refusals'
    for _ in range(config['evaluation']['max_consecutive_holds'] - 1):
        step = rules.robot_refused('unreachable')
    assert step.kind == 'end' and step.failure == 'robot_refused'


def test_a_static_trial_is_unchanged_by_the_motion_rules(config):
    """No body state (the fake world) and a static body state give the same episode."""
    task = head_task()
    runs = []
    for observe_body in (lambda env: None, lambda env: BodyState()):
        controller = make_controller('mpc', task, config, RingPredictor())
        result = run_episode(FakeRingEnv(), controller, task, config, seed=3, record=True, observe_body=observe_body)
        runs.append(result)
    assert runs[0].success and runs[0].steps == runs[1].steps
    np.testing.assert_array_equal(np.asarray(runs[0].grippers), np.asarray(runs[1].grippers))


@pytest.mark.integration
@pytest.mark.parametrize('profile', ['slow', 'withdraw'])
def test_simulated_moving_head_trial_counts_safety_from_the_ground_truth(config, profile):
    """gown_head with the body moving in PyBullet: the trial ends, every move keeps the grippers out of
    the clearance zone of the body as it was when the move was commanded, and a withdrawing body makes the
    robot back out rather than follow it."""
    from garment_insertion_ros.control.evaluate import task_from_scene
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.scene import load_scene
    scene = load_scene('gown_head')
    task = task_from_scene(scene, 'gown_head')
    controller = make_controller('visual_feedback', task, config)
    with InsertionEnv(scene, motion=profile) as env:
        result = run_episode(env, controller, task, config, seed=0)
    assert result.robot_caused_clearance_violations == 0
    assert np.isfinite(result.min_clearance) and result.min_clearance > 0
    if profile == 'withdraw':
        assert result.retreats >= 1
        # never a drag: while the body moved, the cloth stayed well within its strain limit
        assert result.max_strain_while_body_moved < 0.5 * scene.sim.strain_limit, result.max_strain_while_body_moved
        assert result.failure != 'unsafe', result.detail


def test_registration_jitter_below_the_noise_floor_is_no_motion():
    from garment_insertion_ros.control.motion import BodyStateEstimator
    estimator = BodyStateEstimator(still_shift=0.004, still_angle_deg=1.5, speed_floor=0.013)
    rng = np.random.default_rng(0)
    captured = rng.normal(scale=0.05, size=(200, 3))
    assert not estimator.update(captured, 0.0).moved
    for k in range(1, 6):   # a still body seen through 1 mm / 0.3 deg of registration jitter
        jitter = rotation_z(np.deg2rad(rng.uniform(-0.3, 0.3))) @ translation(rng.uniform(-0.001, 0.001, 3))
        seen = captured @ jitter[:3, :3].T + jitter[:3, 3]
        state = estimator.update(seen, 0.1 * k)
        assert not state.moved and state.max_speed(captured) == 0.0
        # planned around as the captured cloud, the clearance grown by the most a still body's points can move
        # (the same for every frame, whatever the jitter), which is more than the jittered cloud moved
        planned, extra = estimator.planning_cloud(seen)
        assert planned is estimator.captured
        radius = np.linalg.norm(captured - captured.mean(axis=0), axis=1).max()
        assert np.isclose(extra, 0.004 + 2 * np.sin(np.deg2rad(0.75)) * radius)
        assert np.linalg.norm(seen - captured, axis=1).max() < extra
    for k in range(6, 12):  # then a real drift of 2 cm/s
        seen = captured + [0.02 * 0.1 * (k - 5), 0.0, 0.0]
        state = estimator.update(seen, 0.1 * k)
    assert state.moved and state.max_speed(captured) > 0.013
    planned, extra = estimator.planning_cloud(seen)
    assert np.array_equal(planned, seen) and extra == 0.0


def test_a_drift_below_the_speed_floor_keeps_its_speed_once_the_body_has_moved():
    # The floor hides jitter on a still body; a slow drift (0.8 cm/s, under the 1.3 cm/s floor) that has
    # carried the body past the still shift is motion, and the clearance needs its speed x reaction time.
    from garment_insertion_ros.control.motion import BodyStateEstimator
    estimator = BodyStateEstimator(still_shift=0.004, still_angle_deg=1.5, speed_floor=0.013)
    captured = np.random.default_rng(1).normal(scale=0.05, size=(200, 3))
    speeds = []
    for k in range(12):
        state = estimator.update(captured + [0.008 * 0.1 * k, 0.0, 0.0], 0.1 * k)
        speeds.append((state.moved, state.max_speed(captured)))
    assert all(speed == 0.0 for moved, speed in speeds if not moved)
    moved_speeds = [speed for moved, speed in speeds if moved]
    assert moved_speeds and np.allclose(moved_speeds, 0.008, rtol=0.05), speeds


@pytest.mark.integration
def test_a_person_stepping_back_under_the_scarf_is_followed_not_dragged():
    """scarf_head with the head stepping back 10 cm at 5 cm/s (faster than the robot plans around): held still,
    the scarf is dragged past most of its strain limit (this start blew up); followed, the strain stays far
    lower, and no follow move comes inside the clearance of the true body where the robot put it."""
    from garment_insertion_ros.control.evaluate import task_from_scene, trial_seed
    from garment_insertion_ros.control.predictors import load_predictor
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.scene import load_scene
    scene = load_scene('scarf_head')
    task = task_from_scene(scene, 'scarf_head')
    predictor = load_predictor(None)
    results = {}
    with InsertionEnv(scene, motion='step_back') as env:
        for follow_max in (0.0, 1.5):
            config = load_control_config(overrides={'motion': {'follow_max': follow_max}})
            controller = make_controller('mpc', task, config, predictor)
            results[follow_max] = run_episode(env, controller, task, config, seed=trial_seed(0, 'scarf_head', 2))
    held, followed = results[0.0], results[1.5]
    limit = scene.sim.strain_limit
    assert held.follows == 0 and followed.follows >= 3
    assert followed.max_strain_while_body_moved < 0.7 * limit < held.max_strain_while_body_moved, \
        (followed.max_strain_while_body_moved, held.max_strain_while_body_moved)
    assert followed.robot_caused_clearance_violations == 0


def _head_on_a_neck():
    """A head-sized ball of points at the origin on a 1 m 'neck' below it: the centroid sits low, so a turn
    moves the neck's far end the most."""
    rng = np.random.default_rng(3)
    head = rng.normal(scale=0.05, size=(200, 3))
    neck = np.column_stack([np.zeros(100), np.zeros(100), np.linspace(-0.1, -1.0, 100)])
    return np.vstack([head, neck])


def test_a_still_body_grows_the_clearance_by_what_the_points_near_the_grippers_can_move():
    from garment_insertion_ros.control.motion import BodyStateEstimator
    captured = _head_on_a_neck()
    estimator = BodyStateEstimator(still_shift=0.004, still_angle_deg=1.5)
    estimator.update(captured, 0.0)
    radii = np.linalg.norm(captured - captured.mean(axis=0), axis=1)
    bounds = 0.004 + 2 * np.sin(np.deg2rad(0.75)) * radii
    grippers = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    reach = 0.05
    _, near = estimator.planning_cloud(captured, grippers, reach)
    within = np.linalg.norm(captured[:, None] - grippers[None], axis=2).min(axis=1) <= reach + bounds.max()
    assert np.isclose(near, bounds[within].max())
    assert near < 0.6 * estimator.still_bound       # the neck's far end is out of the grippers' reach
    _, anywhere = estimator.planning_cloud(captured)
    assert np.isclose(anywhere, bounds.max()) and np.isclose(anywhere, estimator.still_bound)
    _, far = estimator.planning_cloud(captured, grippers + [0.0, 0.0, 3.0], reach)
    assert far == 0.0                               # nothing within reach: nothing to keep a clearance from
    _, unknown = estimator.planning_cloud(captured, np.full((2, 3), np.nan), reach)
    assert unknown == estimator.still_bound         # grippers not known: every point counts


def test_the_offline_observer_adds_the_clearance_the_planner_adds_for_a_still_tracked_body():
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.context import move_reach
    from garment_insertion_ros.control.interface import Observation
    from garment_insertion_ros.control.motion import BodyStateEstimator
    from garment_insertion_ros.control.still_body import StillBodyObserver
    config = load_control_config()
    body = _head_on_a_neck() / 0.1                   # in opening radii, as the simulator's clouds are
    grippers = np.array([[1.2, 0.0, 0.0], [-1.2, 0.0, 0.0]])
    observed = Observation(np.zeros((8, 3)), body, grippers, extra_clearance=0.1)

    class Observer:
        calls = 0

        def __call__(self, env):
            Observer.calls += 1
            return observed

        def summary(self):
            return {'frames': Observer.calls}

    observer = StillBodyObserver(Observer(), config)
    obs = observer(object())                         # an env without a moving body
    estimator = BodyStateEstimator(still_shift=config['motion']['still_shift'],
                                   still_angle_deg=config['motion']['still_angle_deg'])
    estimator.update(body, 0.0)
    _, expected = estimator.planning_cloud(body, grippers, move_reach(config['guard'], 1.0) + 0.1)
    assert expected > 0 and np.isclose(obs.extra_clearance, 0.1 + expected)
    assert obs.body is body and observer.summary() == {'frames': 1}
