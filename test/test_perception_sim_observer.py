"""Perception in the simulated closed loop (perception/sim_observer.py, evaluate-control --observation
perception): the planner's observation comes from realistic camera frames through the perception core."""
import numpy as np
import pytest
import yaml

from garment_insertion_ros.perception.errors import OpeningNotFound

env_module = pytest.importorskip('garment_insertion_ros.sim.env')
from garment_insertion_ros.perception.sim_observer import PerceptionLost, SimObserver  # noqa: E402


def densify_closed(points, per_segment=50):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def test_the_observation_is_the_perceived_opening_in_the_simulators_units():
    env = env_module.InsertionEnv('gown_head')
    observer = SimObserver(seed=3)
    try:
        env.reset(3)
        for step in range(3):
            if step:
                env.move_grippers(env.gripper_positions() + np.array([0.0, 0.0, -0.3]))
            observation = observer(env)
            truth = env.opening_points()
            to_curve = np.linalg.norm(observation.opening[:, None] - densify_closed(truth)[None], axis=2).min(axis=1)
            assert to_curve.mean() * env.scene.scale < 0.008            # metres: the realistic-level accuracy
            assert np.array_equal(observation.grippers, env.gripper_positions())
        body = observation.body
        to_body = np.linalg.norm(body[:, None] - env.body_points()[None], axis=2).min(axis=1)
        assert np.median(to_body) * env.scene.scale < 0.02               # the captured cloud, on the body
        assert observer.stats['frames'] == 3 and not observer.stats['refused']
    finally:
        env.close()


def test_the_body_is_captured_as_the_camera_saw_it_before_the_garment_came_in():
    """The gown held above the head hides part of the head's outline: a body captured from that first frame
    misses the face under the band by centimetres, more than the clearance margin that comes with the cloud.
    Captured from the body alone (before the robot brought the garment in), the cloud covers the head down to
    the target depth within that margin + 1 cm; the simulation itself is untouched."""
    from garment_insertion_ros.control.evaluate import task_from_scene
    from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points
    env = env_module.InsertionEnv('gown_head')
    task = task_from_scene(env.scene, 'gown_head')
    truth = dense_body_surface(env.scene.body, 8000)
    depth = (truth - task.axis_origin) @ task.axis_direction
    head = truth[(depth >= 0) & (depth <= task.target_depth)]
    worst = {}
    try:
        for capture in ('first_frame', 'before_garment'):
            env.reset(0)
            nodes = env.node_positions().copy()
            observation = SimObserver(seed=0, capture=capture)(env)
            np.testing.assert_array_equal(env.node_positions(), nodes)
            _, gap = nearest_points(head, observation.body)
            worst[capture] = (gap.max() - observation.extra_clearance - observation.sample_gap) * env.scene.scale
    finally:
        env.close()
    assert worst['before_garment'] < 0.01 < 0.02 < worst['first_frame'], worst
    with pytest.raises(ValueError):
        SimObserver(capture='later')


def test_a_refused_frame_waits_for_the_next_one_then_perception_is_lost():
    env = env_module.InsertionEnv('gown_head')
    observer = SimObserver(seed=0, max_lost_frames=2)
    try:
        env.reset(0)
        observer(env)
        process, refusals = observer.pipeline.process, []

        def refuse_once(*args, **kwargs):
            if not refusals:
                refusals.append(1)
                raise OpeningNotFound('no_contour', 'a hand in the opening')
            return process(*args, **kwargs)
        observer.pipeline.process = refuse_once
        recovered = observer(env)                      # the next camera frame shows the opening again
        truth = env.opening_points()
        assert np.linalg.norm(recovered.opening[:, None] - truth[None], axis=2).min(axis=1).mean() < 0.1
        assert observer.stats['waited_frames'] == 1 and observer.stats['refused'] == {'no_contour': 1}

        def refuse(*args, **kwargs):
            raise OpeningNotFound('no_contour', 'a hand in the opening')
        observer.pipeline.process = refuse
        with pytest.raises(PerceptionLost, match=r'no opening in 3 frames in a row \(no_contour 3; last: '):
            observer(env)
        result = observer.lost_result(PerceptionLost('lost'))
        assert result.failure == 'perception_lost' and not result.success and result.steps == 3
    finally:
        env.close()


def test_evaluation_rows_say_they_planned_from_perception(tmp_path):
    """One short trial (a 2-decision budget) through the evaluation's own path."""
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.evaluate import build_specs, markdown_table, run_trial, summarise
    from garment_insertion_ros.sim.scene import resolve_scene_path
    scene = yaml.safe_load(open(resolve_scene_path('gown_head')))
    scene['task']['step_budget'] = 2
    path = tmp_path / 'gown_short.yaml'
    path.write_text(yaml.safe_dump(scene))
    specs = build_specs([('gown_short', str(path))], ['mpc'], 1, 0, None, load_control_config(),
                        observations=('ground_truth', 'perception'))
    assert [spec.label for spec in specs] == ['mpc', 'mpc [perception]']
    row = run_trial(specs[1])
    assert row['observation'] == 'perception' and row['controller'] == 'mpc [perception]'
    assert row['perception']['frames'] >= 2 and row['steps'] <= 2
    # every decision and the end: the success rule on what the planner saw, then on the ground truth
    assert 2 <= len(row['seen_and_true']) <= 3
    assert all(0 <= seen <= 1 and 0 <= true <= 1 for seen, _, true, _ in row['seen_and_true'])
    assert row['seen_and_true'][-1][2:] == pytest.approx([row['coverage'], row['depth_quantile']])
    summary = summarise([row])
    assert summary[0]['observation'] == 'perception'
    seen = summary[0]['seen_against_true']
    assert seen['decisions'] == len(row['seen_and_true']) and seen['unconfirmed_successes'] == 0
    assert 0 <= seen['coverage_median_abs_error'] <= 0.2 and 0 <= seen['depth_quantile_median_abs_error'] <= 0.5
    assert 'What the success rule read from perception' in markdown_table(summary, ['mpc [perception]'])
