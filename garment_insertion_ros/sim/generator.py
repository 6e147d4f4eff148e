"""Training-data rollouts (paper Sec. V): a random body, the ring held above it by two grippers on
diametrically opposed nodes, random constant forces on random nodes, and a chain of random gripper
displacements of fixed size delta; every settled step gives one (state, action, next state) tuple.

Determinism: every rollout draws from numpy SeedSequence(seed, shard index, rollout index) and PyBullet
is deterministic, so a shard's contents depend only on (config, seed, shard index).
"""
import dataclasses
import hashlib
import json
import time

import numpy as np

from garment_insertion_ros import __version__
from garment_insertion_ros.sim import bodies, dataset, geometry
from garment_insertion_ros.sim.ring import RingParams, opposite_column
from garment_insertion_ros.sim.world import (ClothWorld, InjectedForce, SimParams, hanging_template,
                                             place_template)

# Bump when a code change alters the tuples a given config produces (part of the config hash, so a
# resumed run never mixes shards from two versions of the simulator).
DATA_VERSION = 2

OBJECT_SETS = {
    'train': bodies.TRAIN_KINDS,
    'test': bodies.TRAIN_KINDS,      # same shapes as training, different seed (the paper's seen test set)
    'unseen': bodies.UNSEEN_KINDS,
}


@dataclasses.dataclass
class GeneratorConfig:
    ring: RingParams = dataclasses.field(default_factory=RingParams)
    sim: SimParams = dataclasses.field(default_factory=SimParams)
    delta: float = 0.3                       # gripper displacement per action (paper: 0.3 m at radius 1 m)
    steps_per_rollout: int = 8
    body_points: int = 512                   # N_b
    start_clearance: tuple = (0.05, 0.4)     # lowest ring node above the body's top at the start
    start_offset_xy: float = 0.5             # gripper midpoint offset from the body's top point
    downward_bias: tuple = (0.3, 1.5)        # per rollout: how strongly the random actions point down
    centring_bias: float = 0.5               # pull of the actions towards the body's vertical axis
    gripper_separation: tuple = (1.2, 1.95)  # allowed distance between the grippers (diameter 2)
    gripper_body_margin: float = 0.15        # grippers never come closer to the body than this
    forces_per_rollout: tuple = (0, 4)       # number of injected forces, inclusive range
    force_max: float = 0.4                   # magnitude bound of each injected force (0.3 moves a node ~0.03)
    initial_settle_steps: int = 400
    initial_settle_min_steps: int = 150      # let the injected forces deform the ring before the first tuple
    tuples_per_shard: int = 250
    # Scene tilt (radians, up to pi/2): per rollout the whole scene (body, ring, actions) is turned by a
    # random angle in [0, scene_tilt_max] about a random horizontal axis, gravity staying vertical. The
    # paper randomises the opening's orientation; without the tilt the ring always faces up, and the model
    # never sees gravity across the opening, as in the hand scenes (ring upright, arm horizontal).
    scene_tilt_max: float = 0.0
    # Garment materials: overrides of the ring's cloth parameters (e.g. {bending_stiffness: 5}); each
    # rollout draws one of them, or the ring itself when this is empty. The paper trains on one
    # material; the dressing scenes range from a thin cotton sleeve to a quilted jacket.
    ring_variants: tuple = ()

    def __post_init__(self):
        check_ring_variants(self.ring_variants)

    def rings(self):
        """The cloth parameters a rollout can draw: one per variant, or the ring itself."""
        return ring_choices(self.ring, self.ring_variants)

    def to_dict(self):
        return dataclasses.asdict(self)

    def hash_dict(self):
        """to_dict without the fields added after data version 2 that keep their default, so data sets made
        before those fields existed keep their hash (and stay resumable)."""
        values = self.to_dict()
        for name, default in _LATER_FIELDS.items():
            if values.get(name) == default:
                values.pop(name)
        return values

    @classmethod
    def from_dict(cls, values):
        return cloth_config_from_dict(cls, values, 'generator')

    def hash(self):
        text = json.dumps({'config': self.hash_dict(), 'data_version': DATA_VERSION}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


_LATER_FIELDS = {'scene_tilt_max': 0.0, 'ring_variants': ()}
VARIABLE_RING_FIELDS = {'height', 'mass', 'stretch_stiffness', 'bending_stiffness', 'damping', 'friction'}


def check_ring_variants(variants):
    for variant in variants:
        unknown = set(variant) - VARIABLE_RING_FIELDS
        if unknown:
            raise ValueError(f'ring_variants may only change {sorted(VARIABLE_RING_FIELDS)}, not {sorted(unknown)} '
                             '(the node count and the radius are what the model and the scale assume)')


def ring_choices(ring, variants):
    """The cloths to draw from: ``ring`` with each variant's overrides, or ``ring`` alone without variants."""
    if not variants:
        return [ring]
    return [dataclasses.replace(ring, **variant) for variant in variants]


def cloth_config_from_dict(cls, values, what):
    """A config dataclass with ``ring`` and ``sim`` sections (and optional ``ring_variants``) from a dict
    as read from YAML (lists become tuples); unknown keys raise ValueError naming ``what``."""
    values = dict(values or {})
    ring = RingParams.from_dict(values.pop('ring', {}))
    sim = SimParams.from_dict(values.pop('sim', {}))
    unknown = set(values) - {f.name for f in dataclasses.fields(cls)}
    if unknown:
        raise ValueError(f'unknown {what} parameters: {sorted(unknown)}')
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    if 'ring_variants' in values:
        values['ring_variants'] = tuple(dict(variant) for variant in values['ring_variants'])
    return cls(ring=ring, sim=sim, **values)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def scene_tilt(rng, tilt_max):
    """Rotation (3x3) by a random angle in [0, tilt_max] about a random horizontal axis; the identity,
    drawing nothing from ``rng``, when tilt_max is 0 (so untilted data sets stay bit-identical)."""
    if tilt_max <= 0:
        return np.eye(3)
    heading = rng.uniform(0, 2 * np.pi)
    axis = (np.cos(heading), np.sin(heading), 0.0)
    return geometry.quat_to_matrix(geometry.quat_from_axis_angle(axis, rng.uniform(0, tilt_max)))


def tilted_body(body, rotation):
    """The body turned by ``rotation`` about the world origin."""
    q = tuple(geometry.matrix_to_quat(rotation))
    return dataclasses.replace(body, position=tuple(rotation @ np.asarray(body.position, float)),
                               orientation=tuple(geometry.quat_multiply(q, body.orientation)))


class RolloutGenerator:
    """Produces tuples for one process; caches the ring's hanging shape (the expensive first settle)."""

    def __init__(self, config, objects='train', seed=0):
        if objects not in OBJECT_SETS:
            raise ValueError(f'objects must be one of {sorted(OBJECT_SETS)}')
        self.config = config
        self.objects = objects
        self.kinds = OBJECT_SETS[objects]
        self.seed = int(seed)
        self.rings = config.rings()
        self._templates = {}       # ring index -> its hanging shape, settled on first use
        self.rejected = 0          # rollouts cut short by a blow-up
        # Counters for the benchmark (not written to the shards).
        self.stats = {'moves': 0, 'sim_steps': 0, 'step_seconds': 0.0, 'contacts': 0, 'moves_in_contact': 0}

    # ------------------------------------------------------------ one rollout
    def _template(self, index):
        if index not in self._templates:
            self._templates[index] = hanging_template(self.rings[index], self.config.sim)
        return self._templates[index]

    def _start(self, rng, body, points, ring_index=0):
        cfg = self.config
        template = self._template(ring_index)
        top = points[np.argmax(points[:, 2])]
        lowest = template[:, 2].min()
        offset = rng.uniform(-cfg.start_offset_xy, cfg.start_offset_xy, size=2)
        centre = np.array([top[0] + offset[0], top[1] + offset[1],
                           top[2] - lowest + rng.uniform(*cfg.start_clearance)])
        column = int(rng.integers(cfg.ring.columns))
        yaw = rng.uniform(0, 2 * np.pi)
        nodes, position, orientation = place_template(template, cfg.ring, column, centre, yaw)
        count = int(rng.integers(cfg.forces_per_rollout[0], cfg.forces_per_rollout[1] + 1))
        held = {column % cfg.ring.columns, opposite_column(cfg.ring, column)}
        free = [n for n in range(cfg.ring.nodes) if n % cfg.ring.columns not in held]
        forces = [InjectedForce(int(free[rng.integers(len(free))]),
                                tuple(float(v) for v in _unit(rng.normal(size=3)) * rng.uniform(0, cfg.force_max)))
                  for _ in range(count)]
        return nodes, position, orientation, column, forces

    def _sample_action(self, rng, grippers, body, axis_xy, bias_down, rotation=np.eye(3)):
        """Targets (2, 3) one random delta-step away, keeping the grippers off the body and the ring
        neither slack-folded nor over-stretched; None when no such action was found. The bias ("down",
        towards the axis) is drawn in the untilted scene frame; ``rotation`` turns it into the world."""
        cfg = self.config
        grippers = grippers @ rotation          # world -> untilted frame (rotation is orthonormal)
        for _ in range(50):
            direction = rng.normal(size=(2, 3))
            direction[:, 2] -= bias_down
            pull = axis_xy - grippers.mean(axis=0)[:2]
            direction[:, :2] += cfg.centring_bias * pull
            step = cfg.delta * _unit(direction)
            targets = grippers + step
            separation = np.linalg.norm(targets[0] - targets[1])
            if not cfg.gripper_separation[0] <= separation <= cfg.gripper_separation[1]:
                continue
            path = np.concatenate([targets, grippers + 0.5 * step]) @ rotation.T
            if body.within(path, cfg.gripper_body_margin).any():
                continue
            return targets @ rotation.T
        return None

    def rollout(self, shard_index, rollout_index, max_tuples):
        """Up to ``max_tuples`` tuples (list of dicts) and a description of the rollout for the metadata."""
        cfg = self.config
        rng = np.random.default_rng([self.seed, shard_index, rollout_index])
        # no draw without variants, so data sets made before ring_variants existed stay bit-identical
        ring_index = int(rng.integers(len(self.rings))) if cfg.ring_variants else 0
        ring = self.rings[ring_index]
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        body = bodies.sample_body(kind, rng)
        points = bodies.surface_points(body, cfg.body_points, seed=int(rng.integers(2 ** 31)))
        nodes, position, orientation, column, forces = self._start(rng, body, points, ring_index)
        bias_down = rng.uniform(*cfg.downward_bias)
        axis_xy = np.asarray(body.position[:2], float)
        body_bottom = points[:, 2].min()        # untilted frame, like axis_xy and the action bias
        rotation = scene_tilt(rng, cfg.scene_tilt_max)
        body, points = tilted_body(body, rotation), (points @ rotation.T).astype(points.dtype)
        nodes, position = nodes @ rotation.T, tuple(rotation @ np.asarray(position, float))
        orientation = tuple(geometry.quat_multiply(geometry.matrix_to_quat(rotation), orientation))
        rollout_id = shard_index * 10000 + rollout_index
        info = {'rollout_id': rollout_id, 'body': body.to_dict(), 'gripper_column': column,
                'forces': [dataclasses.asdict(f) for f in forces], 'downward_bias': bias_down, 'end': 'steps',
                'scene_rotation': rotation.tolist()}
        if cfg.ring_variants:
            info['ring_variant'] = ring_index
        tuples = []
        world = ClothWorld(ring, cfg.sim, body, position, orientation, column, nodes, forces)
        try:
            world.settle(cfg.initial_settle_steps, cfg.initial_settle_min_steps)
            if world.max_strain() > cfg.sim.strain_limit:
                self.rejected += 1
                info['end'] = 'blowup'
                return tuples, info
            indices = np.array([column, opposite_column(cfg.ring, column)], np.int32)
            opening, grippers = world.opening_points(), world.gripper_positions()
            for step in range(max_tuples):
                targets = self._sample_action(rng, grippers, body, axis_xy, bias_down, rotation)
                if targets is None:
                    info['end'] = 'no_action'
                    break
                started = time.process_time()     # CPU time: meaningful on a shared machine
                result = world.move_grippers(targets)
                self._count(result, time.process_time() - started)
                if result.blowup:
                    self.rejected += 1
                    info['end'] = 'blowup'
                    break
                after, grippers_after = world.opening_points(), world.gripper_positions()
                tuples.append({
                    'opening_before': opening, 'opening_after': after,
                    'grippers_before': grippers, 'grippers_after': grippers_after,
                    'gripper_indices': indices, 'body_points': points,
                    'body_center': np.asarray(body.position), 'body_kind': body.kind_code,
                    'rollout_id': rollout_id, 'step': step,
                    'contacts': result.contacts, 'settled': result.settled,
                })
                opening, grippers = after, grippers_after
                if (after @ rotation)[:, 2].max() < body_bottom - 0.2:
                    info['end'] = 'passed_body'     # the ring left the body below: no more interaction
                    break
        finally:
            world.close()
        return tuples, info

    def _count(self, result, seconds):
        self.stats['moves'] += 1
        self.stats['sim_steps'] += result.sim_steps
        self.stats['step_seconds'] += seconds
        self.stats['contacts'] += result.contacts
        self.stats['moves_in_contact'] += int(result.contacts > 0)

    # ------------------------------------------------------------ one shard
    def shard(self, shard_index, count, progress=None):
        """Exactly ``count`` tuples for shard ``shard_index``: (arrays dict, metadata dict)."""
        collected, rollouts = [], []
        rollout_index = 0
        rejected_before = self.rejected
        while len(collected) < count:
            tuples, info = self.rollout(shard_index, rollout_index, min(self.config.steps_per_rollout,
                                                                        count - len(collected)))
            rollout_index += 1
            collected += tuples
            rollouts.append(info)
            if progress is not None:
                progress(len(tuples), info['end'] == 'blowup')
        arrays = {key: np.stack([t[key] for t in collected]) for key in collected[0]}
        metadata = {
            'seed': self.seed, 'shard_index': shard_index, 'objects': self.objects,
            'package_version': __version__, 'data_version': DATA_VERSION, 'config_hash': self.config.hash(), 'config': self.config.to_dict(),
            'body_kinds': list(bodies.BODY_KINDS), 'tuples': count, 'rollouts': rollouts,
            'rejected_rollouts': self.rejected - rejected_before, 'units': 'normalised (opening radius 1)',
        }
        return arrays, metadata


def write_generated_shard(generator, path, shard_index, count, progress=None):
    arrays, metadata = generator.shard(shard_index, count, progress)
    dataset.write_shard(path, arrays, metadata)
    return metadata
