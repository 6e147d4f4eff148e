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


def test_a_refused_frame_is_dead_reckoned_with_the_grippers_then_perception_is_lost():
    env = env_module.InsertionEnv('gown_head')
    observer = SimObserver(seed=0, max_lost_frames=2)
    try:
        env.reset(0)
        first = observer(env)

        def refuse(*args, **kwargs):
            raise OpeningNotFound('no_contour', 'a hand in the opening')
        observer.pipeline.process = refuse
        shift = np.array([0.0, 0.1, -0.2])
        env.move_grippers(env.gripper_positions() + shift)
        moved = np.asarray(env.gripper_positions()) - first.grippers
        reckoned = observer(env)
        assert np.allclose(reckoned.opening, first.opening + moved.mean(axis=0))
        observer(env)
        with pytest.raises(PerceptionLost, match='no opening in 3 frames in a row .*no_contour 3'):
            observer(env)
        assert observer.stats['dead_reckoned'] == 2
        result = observer.lost_result(PerceptionLost('lost'))
        assert result.failure == 'perception_lost' and not result.success
    finally:
        env.close()


def test_evaluation_rows_say_they_planned_from_perception(tmp_path):
    """One short trial (a 2-decision budget) through the evaluation's own path."""
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.evaluate import build_specs, run_trial, summarise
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
    summary = summarise([row])
    assert summary[0]['observation'] == 'perception'
