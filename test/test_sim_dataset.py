"""Shard files: round trip, and clear errors for damaged files without losing the rest of a data set."""
import numpy as np
import pytest

from garment_insertion_ros.sim import dataset
from garment_insertion_ros.sim.dataset import ShardError


def fake_tuples(count=5, n_o=8, n_b=16, seed=0):
    rng = np.random.default_rng(seed)
    return {
        'opening_before': rng.normal(size=(count, n_o, 3)), 'opening_after': rng.normal(size=(count, n_o, 3)),
        'grippers_before': rng.normal(size=(count, 2, 3)), 'grippers_after': rng.normal(size=(count, 2, 3)),
        'gripper_indices': np.tile([0, n_o // 2], (count, 1)), 'body_points': rng.normal(size=(count, n_b, 3)),
        'body_center': rng.normal(size=(count, 3)), 'body_kind': rng.integers(0, 3, count),
        'rollout_id': np.arange(count), 'step': np.arange(count), 'contacts': rng.integers(0, 9, count),
        'settled': np.ones(count, bool),
    }


def test_written_shard_reads_back_identical(tmp_path):
    tuples = fake_tuples()
    path = tmp_path / dataset.shard_name(3)
    dataset.write_shard(path, tuples, {'seed': 7, 'shard_index': 3})
    back = dataset.load_shard(path)
    assert back['metadata'] == {'seed': 7, 'shard_index': 3}
    for key, value in tuples.items():
        expected_dtype = dataset.SCHEMA.get(key, dataset.OPTIONAL.get(key))[0]
        assert back[key].dtype == expected_dtype
        np.testing.assert_array_equal(back[key], np.asarray(value).astype(expected_dtype))
    assert not list(tmp_path.glob('*.partial')), 'no temporary file left behind'


def test_inconsistent_arrays_are_refused_before_writing(tmp_path):
    tuples = fake_tuples()
    tuples['opening_after'] = tuples['opening_after'][:, :5]     # N_o mismatch
    with pytest.raises(ShardError, match='N_o'):
        dataset.write_shard(tmp_path / 'shard-00000.npz', tuples, {})
    assert not list(tmp_path.iterdir())


def _write_set(directory, count):
    for index in range(count):
        dataset.write_shard(directory / dataset.shard_name(index), fake_tuples(seed=index), {'shard_index': index})


def test_truncated_shard_names_the_file_and_the_rest_stays_usable(tmp_path):
    _write_set(tmp_path, 3)
    damaged = tmp_path / dataset.shard_name(1)
    raw = damaged.read_bytes()
    damaged.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ShardError) as info:
        dataset.load_shard(damaged)
    assert str(damaged) in str(info.value) and info.value.path == str(damaged)
    with pytest.raises(ShardError):
        list(dataset.iter_shards(tmp_path))
    results = dict(dataset.iter_shards(tmp_path, errors='skip'))
    assert isinstance(results[str(damaged)], ShardError)
    merged, problems = dataset.load_dataset(tmp_path)
    assert [p.path for p in problems] == [str(damaged)]
    assert len(merged['opening_before']) == 10
    assert [m['shard_index'] for m in merged['metadata']] == [0, 2]


def test_garbage_and_wrong_content_give_shard_errors(tmp_path):
    garbage = tmp_path / 'shard-00000.npz'
    garbage.write_bytes(b'this is not a zip file at all')
    with pytest.raises(ShardError, match='corrupt or truncated'):
        dataset.load_shard(garbage)
    incomplete = tmp_path / 'shard-00001.npz'
    with open(incomplete, 'wb') as f:
        np.savez_compressed(f, opening_before=np.zeros((2, 4, 3), np.float32))
    with pytest.raises(ShardError, match='missing keys'):
        dataset.load_shard(incomplete)
    with pytest.raises(ShardError, match='no such file'):
        dataset.load_shard(tmp_path / 'shard-00009.npz')


def test_finished_shard_tells_done_missing_damaged_and_foreign_shards_apart(tmp_path, capsys):
    path = tmp_path / dataset.shard_name(0)
    settings = {'seed': 7, 'config_hash': 'abc'}
    assert not dataset.finished_shard(str(path), 5, settings)                      # missing
    dataset.write_shard(path, fake_tuples(), dict(settings, tuples=5))
    assert dataset.finished_shard(str(path), 5, settings)
    assert not dataset.finished_shard(str(path), 6, settings)                      # a shorter last shard grew
    with pytest.raises(SystemExit, match=r'other settings \(config_hash, seed\)'):
        dataset.finished_shard(str(path), 5, {'seed': 8, 'config_hash': 'abd'})
    path.write_bytes(path.read_bytes()[:100])
    assert not dataset.finished_shard(str(path), 5, settings)                      # damaged: made again
    assert 'unusable' in capsys.readouterr().err
