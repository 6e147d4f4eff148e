"""The data generator end to end through the CLI: determinism across processes, distinct shards,
resuming, --shard i/n and --check."""
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from garment_insertion_ros.commands import generate as generate_command
from garment_insertion_ros.sim import dataset

SMALL = {'steps_per_rollout': 3, 'body_points': 64, 'tuples_per_shard': 3, 'initial_settle_steps': 100,
         'initial_settle_min_steps': 50, 'sim': {'settle_max_steps': 100}}


def generate(out, config, *extra):
    command = [sys.executable, '-m', 'garment_insertion_ros.commands.generate', '--out', str(out),
               '--tuples', '6', '--seed', '11', '--config', str(config), *extra]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done


def generate_here(capsys, out, config, *extra):
    """The same in this process (no interpreter start-up): returns what it printed on stderr."""
    capsys.readouterr()
    assert generate_command.main(['--out', str(out), '--tuples', '6', '--seed', '11', '--config', str(config),
                                  *extra]) == 0
    return capsys.readouterr().err


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp('generate')
    config = root / 'small.yaml'
    config.write_text(yaml.safe_dump(SMALL))
    first, second = root / 'a', root / 'b'
    log = generate(first, config)
    generate(second, config)
    return first, second, config, log


def test_same_seed_gives_identical_tuples_in_two_processes(two_runs):
    first, second, _, _ = two_runs
    names = sorted(os.listdir(first))
    assert names == ['dataset.json', 'shard-00000.npz', 'shard-00001.npz']
    for name in names[1:]:
        a, b = dataset.load_shard(first / name), dataset.load_shard(second / name)
        for key in dataset.SCHEMA:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        assert a['metadata'] == b['metadata']


def test_shards_differ_and_carry_metadata(two_runs):
    first, _, _, log = two_runs
    a, b = dataset.load_shard(first / 'shard-00000.npz'), dataset.load_shard(first / 'shard-00001.npz')
    assert len(a['step']) == 3 and a['opening_before'].shape[1:] == (32, 3) and a['body_points'].shape[1:] == (64, 3)
    assert not np.array_equal(a['opening_before'], b['opening_before'])
    meta = a['metadata']
    assert meta['seed'] == 11 and meta['shard_index'] == 0 and meta['objects'] == 'train'
    assert meta['package_version'] and len(meta['config_hash']) == 16
    assert meta['config']['ring']['columns'] == 32 and meta['body_kinds'][:3] == ['cylinder', 'sphere', 'box']
    # An action moves each gripper by delta = 0.3; the grasped points follow their grippers.
    moves = np.linalg.norm(a['grippers_after'] - a['grippers_before'], axis=2)
    np.testing.assert_allclose(moves, 0.3, atol=1e-4)
    held = a['opening_after'][np.arange(3)[:, None], a['gripper_indices']]
    np.testing.assert_allclose(held, a['grippers_after'], atol=0.02)
    # The state is chained within a rollout.
    same = a['rollout_id'][1:] == a['rollout_id'][:-1]
    np.testing.assert_array_equal(a['opening_before'][1:][same], a['opening_after'][:-1][same])
    assert 'tuples' in log.stderr and 'rejected' in log.stderr


def test_finished_shards_are_skipped_and_shard_selection_works(two_runs, tmp_path, capsys):
    first, _, config, _ = two_runs
    stamp = os.path.getmtime(first / 'shard-00000.npz')
    assert '2 already finished' in generate_here(capsys, first, config)
    assert os.path.getmtime(first / 'shard-00000.npz') == stamp
    generate_here(capsys, tmp_path, config, '--shard', '1/2')
    assert sorted(p.name for p in tmp_path.glob('shard-*.npz')) == ['shard-00001.npz']
    a, b = dataset.load_shard(tmp_path / 'shard-00001.npz'), dataset.load_shard(first / 'shard-00001.npz')
    np.testing.assert_array_equal(a['opening_after'], b['opening_after'])


def test_check_reports_statistics_and_bad_shards(two_runs, tmp_path, capsys):
    first, _, _, _ = two_runs
    capsys.readouterr()
    assert generate_command.main(['--out', str(first), '--check']) == 0
    assert '6 tuples in 2 usable shards, 0 unusable' in capsys.readouterr().out
    for name in ('shard-00000.npz', 'shard-00001.npz'):
        (tmp_path / name).write_bytes((first / name).read_bytes())
    (tmp_path / 'shard-00001.npz').write_bytes(b'broken')
    assert generate_command.main(['--out', str(tmp_path), '--check']) == 1
    printed = capsys.readouterr().out
    assert 'shard-00001.npz' in printed and '1 unusable' in printed


def test_progress_line_reports_count_rate_eta_and_rejections():
    import io
    from garment_insertion_ros.sim.progress import Progress
    stream = io.StringIO()
    bar = Progress(20, stream=stream, log_every=0.0)
    bar.update(5)
    bar.update(5, blowup=True)
    line = stream.getvalue().splitlines()[-1]
    assert '10/20 tuples' in line and 'rejected blow-ups 1 (50.00% of rollouts)' in line
    assert 'ETA 0:00:0' in line         # 10 more at a rate of thousands per second
    bar.update(10)
    bar.finish()
    assert stream.getvalue().count('20/20') == 1


def test_scene_tilt_turns_body_ring_and_actions_together():
    """A tilted rollout is the untilted scene turned as a whole: in the untilted frame the ring starts
    above the body's top and the grippers keep their distance; with tilt 0 nothing is drawn or turned."""
    from garment_insertion_ros.sim.generator import GeneratorConfig, RolloutGenerator, scene_tilt
    rng = np.random.default_rng(0)
    assert np.array_equal(scene_tilt(rng, 0.0), np.eye(3))
    assert rng.random() == np.random.default_rng(0).random()     # no draw at tilt 0
    config = GeneratorConfig.from_dict(dict(SMALL, scene_tilt_max=1.5))
    assert config.hash() != GeneratorConfig.from_dict(SMALL).hash()
    generator = RolloutGenerator(config, seed=5)
    tilts = []
    for index in range(3):
        tuples, info = generator.rollout(0, index, 2)
        rotation = np.array(info['scene_rotation'])
        assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
        tilts.append(np.degrees(np.arccos(np.clip(rotation[2, 2], -1, 1))))
        for t in tuples[:1]:
            upright_ring, upright_body = t['opening_before'] @ rotation, t['body_points'] @ rotation
            assert upright_ring[:, 2].mean() > upright_body[:, 2].max()
            assert np.linalg.norm(t['grippers_after'] - t['grippers_before'], axis=1) == pytest.approx(
                [config.delta] * 2, abs=0.02)
    assert max(tilts) > 5.0


def test_ring_variants_are_drawn_per_rollout_and_change_the_cloth():
    """Each rollout draws one of the variants (recorded in its metadata) and simulates that cloth; a
    variant may not change the node count or the radius; without variants the data set's hash stays
    what it was before the option existed, so old data sets stay resumable."""
    from garment_insertion_ros.sim.generator import GeneratorConfig, RolloutGenerator
    assert GeneratorConfig().hash() == GeneratorConfig.from_dict({'ring_variants': []}).hash()
    with pytest.raises(ValueError, match='columns'):
        GeneratorConfig.from_dict({'ring_variants': [{'columns': 16}]})
    variants = [{'bending_stiffness': 2.0, 'stretch_stiffness': 200.0}, {'bending_stiffness': 150.0}]
    config = GeneratorConfig.from_dict(dict(SMALL, ring_variants=variants))
    assert config.hash() != GeneratorConfig.from_dict(SMALL).hash()
    assert [ring.bending_stiffness for ring in config.rings()] == [2.0, 150.0]
    assert config.rings()[1].stretch_stiffness == config.ring.stretch_stiffness
    generator = RolloutGenerator(config, seed=3)
    drawn = [generator.rollout(0, index, 1)[1]['ring_variant'] for index in range(8)]
    assert set(drawn) == {0, 1}
    assert [RolloutGenerator(config, seed=3).rollout(0, index, 1)[1]['ring_variant'] for index in range(3)] == drawn[:3]
    # the soft ring sags more from its grippers than the stiff one
    soft, stiff = (generator._template(index) for index in (0, 1))
    assert soft[:, 2].min() < stiff[:, 2].min() - 0.05


def test_a_cloth_that_does_not_hang_stably_is_refused_with_its_parameters():
    """PyBullet blows this stiff cloth up at damping 0.1 (all of its first rollouts ended as blow-ups):
    the generator says so when it settles the cloth's hanging shape instead of wasting every rollout."""
    from garment_insertion_ros.sim.generator import GeneratorConfig, RolloutGenerator
    config = GeneratorConfig.from_dict(dict(SMALL, ring_variants=[{'bending_stiffness': 150.0,
                                                                   'stretch_stiffness': 800.0}]))
    with pytest.raises(ValueError, match='bending_stiffness=150.0.*does not hang stably'):
        RolloutGenerator(config, seed=0).rollout(0, 0, 1)
