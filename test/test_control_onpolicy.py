"""On-policy data collection (control/onpolicy.py, `collect-onpolicy`): the scenes it builds, the exploring
controller's safety, the labelling of recorded moves, and shards that resume and that training reads."""
import numpy as np
import pytest
import yaml

from garment_insertion_ros.commands import collect_onpolicy
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.context import task_safety_limits
from garment_insertion_ros.control.episode import EpisodeResult
from garment_insertion_ros.control.guard import CommandGuard
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.control.mpc import MPCController
from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.onpolicy import ExploringController, OnPolicyConfig, episode_scene, episode_tuples
from garment_insertion_ros.control.predictors import ZeroDisplacementPredictor
from garment_insertion_ros.dynamics.shards import load_tuples
from garment_insertion_ros.sim import bodies, dataset
from garment_insertion_ros.sim.env import InsertionEnv

SMALL = {'body_points': 64, 'step_budget': 4, 'tuples_per_shard': 3}


def scenes(horizontal_fraction, count=6):
    config = OnPolicyConfig(horizontal_fraction=horizontal_fraction)
    return [episode_scene(config, np.random.default_rng(seed)) for seed in range(count)]


def test_upright_scenes_start_above_the_body_and_insert_downwards():
    for scene in scenes(0.0):
        points = bodies.surface_points(scene.body, scene.body_points, seed=0)
        assert np.allclose(scene.task.axis_direction, (0, 0, -1))
        assert np.isclose(scene.task.axis_origin[2], points[:, 2].max())
        assert scene.grippers.centre[2] > points[:, 2].max() + 1.0
        assert 0 < scene.task.target_depth < np.ptp(points[:, 2])


def test_turned_scenes_hold_the_ring_upright_in_front_of_the_body_like_the_hand_scenes():
    for scene in scenes(1.0):
        axis = np.asarray(scene.task.axis_direction)
        assert abs(axis[2]) < 1e-9 and np.isclose(np.linalg.norm(axis), 1)
        assert np.allclose(np.abs(scene.grippers.grasp_direction), (0, 0, 1))     # one gripper above the other
        assert np.allclose(scene.grippers.opening_normal, -axis)
        points = bodies.surface_points(scene.body, scene.body_points, seed=0)
        ahead = (points - np.asarray(scene.task.axis_origin)) @ axis
        assert ahead.min() > -1e-6                       # the axis origin is the body's front end
        assert np.allclose(scene.forces.direction, (0, 0, -1))   # gravity-like forces are not turned


def test_scenes_are_deterministic_per_seed_and_draw_the_configured_cloths():
    config = OnPolicyConfig(ring_variants=({'bending_stiffness': 5.0}, {'bending_stiffness': 150.0}))
    a = episode_scene(config, np.random.default_rng(3))
    b = episode_scene(config, np.random.default_rng(3))
    assert a.to_dict() == b.to_dict()
    drawn = {episode_scene(config, np.random.default_rng(s)).ring.bending_stiffness for s in range(20)}
    assert drawn == {5.0, 150.0}


def test_config_rejects_what_would_leave_the_training_distribution():
    with pytest.raises(ValueError, match='training bodies'):
        OnPolicyConfig(kinds=('head',))
    with pytest.raises(ValueError, match='ring_variants'):
        OnPolicyConfig(ring_variants=({'columns': 16},))
    with pytest.raises(ValueError, match='unknown'):
        OnPolicyConfig.from_dict({'explor': 0.1})


@pytest.fixture(scope='module')
def started_env():
    scene = episode_scene(OnPolicyConfig(body_points=64), np.random.default_rng(1))
    env = InsertionEnv(scene)
    env.reset(0)
    yield scene, env
    env.close()


def test_exploring_moves_pass_the_command_guard_and_leave_the_mpc_choice(started_env):
    scene, env = started_env
    task, config = task_from_scene(scene, scene.name), load_control_config(overrides={'mpc': {'n_candidates': 64}})
    obs = Observation(env.opening_points(), env.body_points(), env.gripper_positions())
    guard = CommandGuard(task_safety_limits(config['guard'], task, obs.body))
    always = ExploringController(MPCController(task, config, ZeroDisplacementPredictor()), explore=1.0)
    never = ExploringController(MPCController(task, config, ZeroDisplacementPredictor()), explore=0.0)
    always.reset(5)
    never.reset(5)
    for _ in range(10):
        explored, chosen = always.act(obs), never.act(obs)
        assert explored.info.get('explored') and not chosen.info.get('explored')
        for decision in (explored, chosen):
            targets, verdict = guard.gate(obs.grippers, decision.targets, obs.body)
            assert targets is not None, verdict.reasons
            assert np.allclose(np.linalg.norm(decision.targets - obs.grippers, axis=1), task.delta)


def test_recorded_moves_become_tuples_up_to_the_first_flagged_one(started_env):
    scene, env = started_env
    limit = scene.sim.strain_limit
    openings = [np.full((32, 3), float(i)) for i in range(4)]
    grippers = [np.full((2, 3), float(i)) for i in range(4)]
    result = EpisodeResult(success=False, openings=openings, grippers=grippers,
                           strains=[0.1, limit + 0.01, 0.1])
    tuples = episode_tuples(env, result, rollout_id=7)
    assert len(tuples) == 1
    assert np.array_equal(tuples[0]['opening_before'], openings[0])
    assert np.array_equal(tuples[0]['grippers_after'], grippers[1])
    assert tuples[0]['rollout_id'] == 7 and tuples[0]['body_kind'] == scene.body.kind_code
    result.strains = [0.1, 0.1, 0.1]
    result.openings[3] = np.full((32, 3), np.nan)
    assert [t['step'] for t in episode_tuples(env, result, 0)] == [0, 1]


def test_collect_writes_shards_that_resume_and_that_training_reads(tmp_path, capsys):
    config = tmp_path / 'small.yaml'
    config.write_text(yaml.safe_dump(SMALL))
    control = tmp_path / 'control.yaml'
    control.write_text(yaml.safe_dump(load_control_config(overrides={'mpc': {'n_candidates': 32}})))
    out = tmp_path / 'onpolicy'
    args = ['--out', str(out), '--tuples', '5', '--seed', '2', '--config', str(config),
            '--control-config', str(control)]
    assert collect_onpolicy.main(args) == 0
    paths = dataset.shard_paths(out)
    assert len(paths) == 2
    first = [dataset.load_shard(p) for p in paths]
    assert [len(s['step']) for s in first] == [3, 2]
    meta = first[0]['metadata']
    assert meta['objects'] == 'onpolicy' and meta['checkpoint_sha256'] and meta['rollouts']
    arrays, manifest = load_tuples(paths)
    assert len(arrays['opening_before']) == 5 and len(manifest) == 2
    moved = np.linalg.norm(arrays['grippers_after'] - arrays['grippers_before'], axis=-1)
    assert np.allclose(moved, 0.3, atol=0.02)         # the executed steps of size delta

    capsys.readouterr()
    assert collect_onpolicy.main(args) == 0            # resume: nothing left to do, nothing rewritten
    assert '2 already finished' in capsys.readouterr().err
    assert [dataset.load_shard(p)['opening_after'].tobytes() for p in paths] == \
        [s['opening_after'].tobytes() for s in first]
    config.write_text(yaml.safe_dump(dict(SMALL, explore=0.5)))
    with pytest.raises(SystemExit, match='other settings'):
        collect_onpolicy.main(args)
