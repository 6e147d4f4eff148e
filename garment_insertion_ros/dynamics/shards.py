"""Reading training tuples (the shard format of docs/architecture.md) for the dynamics models.

Uses ``sim.dataset.load_shard`` / ``iter_shards`` when the simulator package provides them, so both
parts agree on one reader; the fallback below implements the same documented contract (same keys,
same ``ShardError``-style messages) so the dynamics code can be developed and tested on its own.
"""
import glob
import hashlib
import os

import numpy as np

TUPLE_KEYS = ('opening_before', 'opening_after', 'grippers_before', 'grippers_after', 'body_points')

try:  # the simulator's reader is the reference implementation of the contract
    from garment_insertion_ros.sim.dataset import ShardError, load_shard as _sim_load_shard
except ImportError:  # sim/dataset.py not written yet (or a dynamics-only install)
    _sim_load_shard = None

    class ShardError(Exception):
        def __init__(self, path, reason):
            super().__init__(f'{path}: {reason}')
            self.path, self.reason = path, reason


def _fallback_load_shard(path):
    try:
        with np.load(path, allow_pickle=False) as archive:
            data = {key: archive[key] for key in archive.files}
    except Exception as exc:  # zipfile/np errors for truncated or corrupt files
        raise ShardError(path, f'cannot read shard ({type(exc).__name__}: {exc})') from exc
    return data


def load_shard(path):
    """One shard as a dict of arrays, checked for the keys and shapes the dynamics models need."""
    data = _sim_load_shard(path) if _sim_load_shard is not None else _fallback_load_shard(path)
    missing = [key for key in TUPLE_KEYS if key not in data]
    if missing:
        raise ShardError(path, f'missing keys {missing}')
    count = len(data['opening_before'])
    expected = {'opening_before': (count, None, 3), 'opening_after': data['opening_before'].shape,
                'grippers_before': (count, 2, 3), 'grippers_after': (count, 2, 3),
                'body_points': (count, None, 3)}
    for key, shape in expected.items():
        found = np.shape(data[key])
        if len(found) != len(shape) or any(s is not None and s != f for s, f in zip(shape, found)):
            raise ShardError(path, f'{key} has shape {found}, expected {shape} (None = any)')
    return data


def shard_paths(directory):
    """Sorted shard files of one data folder (a single .npz file is accepted too)."""
    if os.path.isfile(directory):
        return [directory]
    paths = sorted(glob.glob(os.path.join(directory, '*.npz')))
    if not paths:
        raise FileNotFoundError(f'{directory}: no *.npz shards')
    return paths


def file_sha256(path):
    digest = hashlib.sha256()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            digest.update(block)
    return digest.hexdigest()


def load_tuples(paths):
    """Concatenate the model-relevant arrays of several shards; returns (arrays, manifest).

    The manifest (file name, sha256, tuple count) is what a checkpoint records as "the exact data".
    ``rollout_key`` identifies a rollout across shards so train/validation splits never share one.
    """
    parts, manifest = [], []
    for path in paths:
        data = load_shard(path)
        count = len(data['opening_before'])
        rollout = data.get('rollout_id', np.zeros(count, np.int64)).astype(np.int64)
        shard_index = len(manifest)
        part = {key: np.asarray(data[key], np.float32) for key in TUPLE_KEYS}
        part['rollout_key'] = shard_index * 1_000_000 + rollout
        part['body_kind'] = np.asarray(data.get('body_kind', np.full(count, -1)), np.int64)
        parts.append(part)
        metadata = data.get('metadata')
        kinds = metadata.get('body_kinds') if isinstance(metadata, dict) else None
        manifest.append({'file': os.path.abspath(path), 'sha256': file_sha256(path), 'tuples': int(count),
                         'body_kinds': kinds})
    n_opening = {p['opening_before'].shape[1] for p in parts}
    if len(n_opening) > 1:
        raise ShardError(paths[0], f'shards disagree on the number of opening points: {sorted(n_opening)}')
    arrays = {}
    for key in parts[0]:
        if key == 'body_points':
            arrays[key] = [row for p in parts for row in p[key]]  # N_b may differ between shards
        else:
            arrays[key] = np.concatenate([p[key] for p in parts])
    return arrays, manifest
