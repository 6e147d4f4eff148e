"""Synthetic scenes and shards in the sim's shard format, for tests and benchmarks only.

The "physics" is a cheap analytic stand-in (grasped points follow the grippers, the rest of the ring
follows with a smooth fall-off and is pushed out of a spherical body), enough for a model to have
something learnable; it is never used to report model accuracy.
"""
import json
import os

import numpy as np


def ring(n_points, radius=1.0, centre=(0.0, 0.0, 0.0), tilt=0.0):
    angle = np.linspace(0.0, 2.0 * np.pi, n_points, endpoint=False)
    points = np.stack([np.cos(angle), np.sin(angle) * np.cos(tilt), np.sin(angle) * np.sin(tilt)], 1) * radius
    return points + np.asarray(centre)


def sphere_points(n_points, radius, rng, centre=(0.0, 0.0, 0.0)):
    direction = rng.normal(size=(n_points, 3))
    return direction / np.linalg.norm(direction, axis=1, keepdims=True) * radius + np.asarray(centre)


def contact_scene(n_opening, n_body, seed=0, height=0.45):
    """A ring of radius 1 lowered over a sphere of radius 0.8 so that part of it touches: the kind of
    state the MPC predicts from mid-insertion. Returns opening, body, grippers (2,3), rng."""
    rng = np.random.default_rng(seed)
    body = sphere_points(n_body, 0.8, rng)
    opening = ring(n_opening, 1.0, centre=(0.25, 0.0, height), tilt=0.3) + rng.normal(0, 0.02, (n_opening, 3))
    grippers = opening[[0, n_opening // 2]].copy()
    return opening, body, grippers, rng


def random_targets(grippers, count, rng, step=0.3):
    direction = rng.normal(size=(count, 2, 3))
    return grippers[None] + step * direction / np.linalg.norm(direction, axis=2, keepdims=True)


def _toy_step(opening, body_centre, body_radius, grippers_before, grippers_after, indices):
    moved = opening.copy()
    for gripper in range(2):
        ring_distance = np.abs((np.arange(len(opening)) - indices[gripper] + len(opening) // 2)
                               % len(opening) - len(opening) // 2)
        falloff = np.exp(-(ring_distance / 4.0) ** 2)
        moved += falloff[:, None] * (grippers_after[gripper] - grippers_before[gripper])
    offset = moved - body_centre
    distance = np.linalg.norm(offset, axis=1, keepdims=True)
    inside = distance < body_radius + 0.05
    return np.where(inside, body_centre + offset / distance * (body_radius + 0.05), moved)


def write_synthetic_shards(directory, n_tuples, n_opening=16, n_body=64, tuples_per_shard=None, seed=0):
    """Shards in the sim's documented format (keys, dtypes, metadata) filled by ``_toy_step``."""
    os.makedirs(directory, exist_ok=True)
    rng = np.random.default_rng(seed)
    tuples_per_shard = tuples_per_shard or n_tuples
    paths = []
    for shard_index, start in enumerate(range(0, n_tuples, tuples_per_shard)):
        count = min(tuples_per_shard, n_tuples - start)
        fields = {k: [] for k in ('opening_before', 'opening_after', 'grippers_before', 'grippers_after',
                                  'gripper_indices', 'body_points', 'body_center', 'body_kind', 'rollout_id',
                                  'step')}
        for i in range(count):
            centre = rng.uniform(-2, 2, 3)
            radius = rng.uniform(0.4, 0.8)
            body = sphere_points(n_body, radius, rng, centre)
            opening = ring(n_opening, 1.0, centre + [0.0, 0.0, radius + rng.uniform(-0.3, 0.5)],
                           tilt=rng.uniform(-0.3, 0.3)) + rng.normal(0, 0.03, (n_opening, 3))
            indices = np.array([0, n_opening // 2])
            before = opening[indices]
            after = random_targets(before, 1, rng)[0]
            values = (opening, _toy_step(opening, centre, radius, before, after, indices), before, after,
                      indices, body, centre, 0, start + i, 0)
            for key, value in zip(fields, values):
                fields[key].append(value)
        dtypes = {'gripper_indices': np.int32, 'body_kind': np.int32, 'rollout_id': np.int32, 'step': np.int32}
        arrays = {k: np.asarray(v, dtypes.get(k, np.float32)) for k, v in fields.items()}
        arrays['metadata'] = np.array(json.dumps({'synthetic': True, 'seed': seed, 'shard_index': shard_index,
                                                  'body_kinds': ['sphere']}))
        path = os.path.join(directory, f'shard-{shard_index:05d}.npz')
        np.savez_compressed(path, **arrays)
        paths.append(path)
    return paths
