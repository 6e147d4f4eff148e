"""Shard files: one compressed .npz of (state, action, next state) tuples each (docs/architecture.md).

Writing is atomic (temporary file, then rename) so an interrupted run never leaves a half shard under
the final name; reading validates keys, shapes and dtypes and raises ShardError naming the file.
"""
import glob
import json
import os
import sys
import zipfile
import zlib

import numpy as np

SHARD_PATTERN = 'shard-*.npz'

# key -> (dtype, shape after the leading T; strings name sizes shared between keys)
SCHEMA = {
    'opening_before': (np.float32, ('N_o', 3)),
    'opening_after': (np.float32, ('N_o', 3)),
    'grippers_before': (np.float32, (2, 3)),
    'grippers_after': (np.float32, (2, 3)),
    'gripper_indices': (np.int32, (2,)),
    'body_points': (np.float32, ('N_b', 3)),
    'body_center': (np.float32, (3,)),
    'body_kind': (np.int32, ()),
    'rollout_id': (np.int32, ()),
    'step': (np.int32, ()),
}
# Extra per-tuple diagnostics (not needed for training; readers may ignore them).
OPTIONAL = {
    'contacts': (np.int32, ()),
    'settled': (np.bool_, ()),
}


class ShardError(Exception):
    """A shard file that cannot be used; ``path`` says which one, ``reason`` why."""

    def __init__(self, path, reason):
        super().__init__(f'{path}: {reason}')
        self.path = str(path)
        self.reason = reason


def shard_name(index):
    return f'shard-{index:05d}.npz'


def _check(path, data):
    missing = [k for k in SCHEMA if k not in data] + ([] if 'metadata' in data else ['metadata'])
    if missing:
        raise ShardError(path, f'missing keys {missing}')
    count = len(data['opening_before'])
    sizes = {}
    for key, (dtype, shape) in {**SCHEMA, **{k: v for k, v in OPTIONAL.items() if k in data}}.items():
        array = data[key]
        if array.dtype != dtype:
            raise ShardError(path, f'{key} has dtype {array.dtype}, expected {np.dtype(dtype)}')
        if array.ndim != 1 + len(shape) or array.shape[0] != count:
            raise ShardError(path, f'{key} has shape {array.shape}, expected ({count}, ...) with {len(shape)} more dims')
        for name, actual in zip(shape, array.shape[1:]):
            expected = sizes.setdefault(name, actual) if isinstance(name, str) else name
            if actual != expected:
                raise ShardError(path, f'{key} has shape {array.shape}: size {name} should be {expected}')
    for key in ('opening_before', 'opening_after', 'grippers_before', 'grippers_after', 'body_points'):
        if not np.all(np.isfinite(data[key])):
            raise ShardError(path, f'{key} holds non-finite values')


def write_shard(path, tuples, metadata):
    """Write ``tuples`` (dict of arrays, see SCHEMA) and ``metadata`` (JSON-able dict) atomically."""
    path = str(path)
    arrays = {k: np.asarray(v, dtype=SCHEMA.get(k, OPTIONAL.get(k, (None,)))[0]) for k, v in tuples.items()}
    arrays['metadata'] = np.array(json.dumps(metadata, sort_keys=True))
    _check(path, arrays)
    temporary = path + '.partial'
    with open(temporary, 'wb') as f:
        np.savez_compressed(f, **arrays)
    os.replace(temporary, path)


def load_shard(path):
    """Read one shard: a dict of arrays plus ``metadata`` as a parsed dict. Raises ShardError."""
    path = str(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            data = {key: archive[key] for key in archive.files}
    except FileNotFoundError:
        raise ShardError(path, 'no such file') from None
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as exc:
        raise ShardError(path, f'corrupt or truncated ({type(exc).__name__}: {exc})') from None
    _check(path, data)
    try:
        data['metadata'] = json.loads(str(data['metadata'][()]))
    except (json.JSONDecodeError, TypeError) as exc:
        raise ShardError(path, f'metadata is not JSON ({exc})') from None
    return data


def finished_shard(path, expected_tuples, settings):
    """For resuming a data set: True when ``path`` is a valid shard of ``expected_tuples`` whose metadata
    has every key of ``settings`` with the same value; False when it is missing, or unusable (it is to be
    made again; the reason goes to stderr). Raises SystemExit for a shard made with other settings, so
    a rerun never mixes two data sets in one folder."""
    if not os.path.exists(path):
        return False
    try:
        meta = load_shard(path)['metadata']
    except ShardError as exc:
        print(f'making an unusable shard again: {exc}', file=sys.stderr)
        return False
    differing = sorted(key for key, value in settings.items() if meta.get(key) != value)
    if differing:
        raise SystemExit(f'{path} was made with other settings ({", ".join(differing)}); '
                         'use another --out or remove it')
    return meta.get('tuples') == expected_tuples


def shard_paths(directory):
    return sorted(glob.glob(os.path.join(str(directory), SHARD_PATTERN)))


def iter_shards(directory, errors='raise'):
    """Yield (path, shard dict) for every shard in ``directory``, in name order.

    errors='raise' raises the first ShardError; errors='skip' yields (path, ShardError) for bad files and
    carries on, so one damaged file never makes the rest of a data set unusable.
    """
    if errors not in ('raise', 'skip'):
        raise ValueError("errors must be 'raise' or 'skip'")
    for path in shard_paths(directory):
        try:
            yield path, load_shard(path)
        except ShardError as exc:
            if errors == 'raise':
                raise
            yield path, exc


def load_dataset(directory, errors='skip'):
    """Concatenate all usable shards of a directory: (arrays dict, list of ShardError for skipped files)."""
    parts, problems = [], []
    for path, shard in iter_shards(directory, errors=errors):
        if isinstance(shard, ShardError):
            problems.append(shard)
        else:
            parts.append(shard)
    if not parts:
        return {}, problems
    keys = [k for k in parts[0] if k != 'metadata']
    merged = {k: np.concatenate([part[k] for part in parts if k in part]) for k in keys
              if all(k in part for part in parts)}
    merged['metadata'] = [part['metadata'] for part in parts]
    return merged, problems
