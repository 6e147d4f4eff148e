"""On-policy training data (data aggregation in the manner of DAgger): closed-loop MPC episodes on random
training bodies, every executed move labelled by the simulator as one (state, action, next state) tuple in
the generator's shard format (sim/dataset.py), so ``train`` takes these shards beside the random-action ones.

Why: the random-action data (sim/generator.py) cover the states a random walk reaches; the MPC steers the
opening into other ones (held wide apart, stretched around a body), where the model extrapolates. Here
the model's own controller chooses the moves, and a share ``explore`` of them is a random safe candidate
instead, so the data also show the alternatives next to the chosen path.

The scenes are built from the training bodies only (cylinder, sphere, box; never the dressing scenes'
heads and hands): half of them upright like the head scenes, half turned a quarter turn about a horizontal
axis like the hand scenes (the ring upright, one gripper above the other, gravity across the opening).
Determinism: episode k of shard i draws from SeedSequence(seed, i, k); with the same checkpoint a shard's
contents depend only on (config, control config, seed, shard index).
"""
import dataclasses
import hashlib
import json

import numpy as np

from garment_insertion_ros.control.episode import run_episode
from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.interface import Controller, Decision
from garment_insertion_ros.control.mpc import MPCController
from garment_insertion_ros.control.sampling import sample_candidates
from garment_insertion_ros.sim import bodies, geometry
from garment_insertion_ros.sim.camera import CameraSpec
from garment_insertion_ros.sim.generator import check_ring_variants, cloth_config_from_dict, ring_choices, tilted_body
from garment_insertion_ros.sim.ring import RingParams
from garment_insertion_ros.sim.scene import ForceInjection, GripperStart, Scene, TaskSpec
from garment_insertion_ros.sim.world import SimParams

# Bump when a code change alters the tuples a given config produces (part of the config hash).
ONPOLICY_VERSION = 1
# A shard gives up after this many episodes in a row without a usable move (a broken config or model).
MAX_EMPTY_EPISODES = 25


@dataclasses.dataclass
class OnPolicyConfig:
    ring: RingParams = dataclasses.field(default_factory=RingParams)
    sim: SimParams = dataclasses.field(default_factory=SimParams)
    # cloth overrides, one drawn per episode (as GeneratorConfig.ring_variants); empty: the ring itself
    ring_variants: tuple = ()
    kinds: tuple = bodies.TRAIN_KINDS
    horizontal_fraction: float = 0.5      # share of scenes turned like the hand scenes
    explore: float = 0.2                  # share of moves that take a random safe candidate
    step_budget: int = 30                 # decisions per episode
    delta: float = 0.3                    # gripper step (the scenes' and the generator's)
    start_distance: float = 1.3           # gripper midpoint in front of the body's end along the axis
    position_variation: float = 0.3       # seeded offset of that start per axis (+-)
    depth_fraction: tuple = (0.3, 0.7)    # target depth as a share of the body's length along the axis
    force_count: tuple = (0, 4)           # injected forces (the rest of a garment), inclusive range
    force_magnitude: tuple = (0.0, 0.3)
    body_points: int = 512
    tuples_per_shard: int = 250

    def __post_init__(self):
        check_ring_variants(self.ring_variants)
        unknown_kinds = set(self.kinds) - set(bodies.TRAIN_KINDS)
        if unknown_kinds:
            raise ValueError(f'kinds must be training bodies {bodies.TRAIN_KINDS}, not {sorted(unknown_kinds)}')
        if not 0.0 <= self.explore <= 1.0 or not 0.0 <= self.horizontal_fraction <= 1.0:
            raise ValueError('explore and horizontal_fraction must lie in [0, 1]')

    def rings(self):
        return ring_choices(self.ring, self.ring_variants)

    def to_dict(self):
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values):
        return cloth_config_from_dict(cls, values, 'on-policy')


def collection_hash(config, control_config, checkpoint_sha):
    """What a shard's contents depend on, besides the seed and its index."""
    text = json.dumps({'config': config.to_dict(), 'control': control_config, 'checkpoint': checkpoint_sha,
                       'version': ONPOLICY_VERSION}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _quarter_turn(rng):
    """(rotation, grasp direction before it): a quarter turn about a random horizontal axis h, and the
    horizontal direction that it turns to vertical (so one gripper ends up above the other)."""
    heading = rng.uniform(0, 2 * np.pi)
    h = np.array([np.cos(heading), np.sin(heading), 0.0])
    rotation = geometry.quat_to_matrix(geometry.quat_from_axis_angle(h, np.pi / 2))
    return rotation, np.array([-np.sin(heading), np.cos(heading), 0.0])


def episode_scene(config, rng, name='onpolicy'):
    """A random scene: a training body, the ring in front of one end of it, a task along the body to a
    random depth; upright, or a quarter turn over (``horizontal_fraction``)."""
    rings = config.rings()
    ring = rings[int(rng.integers(len(rings)))]
    kind = config.kinds[int(rng.integers(len(config.kinds)))]
    body = bodies.sample_body(kind, rng)
    points = bodies.surface_points(body, config.body_points, seed=0)
    top, bottom = points[:, 2].max(), points[:, 2].min()
    centre_xy = points[:, :2].mean(axis=0)
    horizontal = rng.random() < config.horizontal_fraction
    if horizontal:
        rotation, grasp = _quarter_turn(rng)
        spin_deg = 20.0      # as the hand scenes: the grippers stay one above the other
    else:
        rotation, spin_deg = np.eye(3), 180.0
        angle = rng.uniform(0, 2 * np.pi)
        grasp = np.array([np.cos(angle), np.sin(angle), 0.0])
    depth = rng.uniform(*config.depth_fraction) * (top - bottom)
    origin = np.array([centre_xy[0], centre_xy[1], top])
    start = origin + np.array([0.0, 0.0, config.start_distance])
    turn = lambda v: tuple(float(x) for x in rotation @ np.asarray(v, float))  # noqa: E731
    return Scene(
        name=name, scale=1.0, body=tilted_body(body, rotation), ring=ring, sim=config.sim,
        grippers=GripperStart(centre=turn(start), opening_normal=turn((0, 0, 1)), grasp_direction=turn(grasp),
                              grasp_column=int(rng.integers(ring.columns)),
                              position_variation=config.position_variation, rotation_variation_deg=spin_deg),
        forces=ForceInjection(count=tuple(config.force_count), magnitude=tuple(config.force_magnitude),
                              direction=(0.0, 0.0, -1.0), direction_spread=2.0),
        camera=CameraSpec.from_dict({}),
        task=TaskSpec(axis_origin=turn(origin), axis_direction=turn((0, 0, -1)), target_depth=float(depth),
                      step_budget=config.step_budget, delta=config.delta),
        body_points=config.body_points,
        description=f'on-policy {kind}, {"horizontal" if horizontal else "upright"}')


class ExploringController(Controller):
    """The MPC, except that with probability ``explore`` a move is a uniformly drawn candidate that passes
    the same safety filter (never one the command guard would reject)."""

    name = 'mpc_exploring'

    def __init__(self, mpc, explore):
        super().__init__(mpc.task, mpc.config)
        self.mpc = mpc
        self.explore = float(explore)
        self.rng = np.random.default_rng()

    def reset(self, seed=None):
        self.mpc.reset(seed)
        self.rng = np.random.default_rng(None if seed is None else [int(seed), 1])

    def act(self, obs):
        decision = self.mpc.act(obs)
        if decision.targets is None or self.rng.random() >= self.explore:
            return decision
        candidates = sample_candidates(self.rng, obs.grippers, self.mpc.n_candidates, self.mpc.delta)
        safe, _ = self.mpc.safe_mask(self.mpc.bodies.get(obs.body), obs.grippers, candidates, obs.body)
        if not safe.any():
            return decision
        choice = candidates[self.rng.choice(np.flatnonzero(safe))]
        return Decision(choice.copy(), {'explored': True})


def episode_tuples(env, result, rollout_id):
    """The labelled moves of a recorded episode: every executed move whose result the simulator did not
    flag (strain past the scene's limit, or non-finite); the episode ends at a flagged one."""
    limit = env.scene.sim.strain_limit
    body = env.scene.body
    points = env.body_points().astype(np.float32)
    tuples = []
    for step, strain in enumerate(result.strains):
        before, after = result.openings[step], result.openings[step + 1]
        if not (np.isfinite(strain) and strain <= limit and np.all(np.isfinite(after))):
            break
        tuples.append({
            'opening_before': before, 'opening_after': after,
            'grippers_before': result.grippers[step], 'grippers_after': result.grippers[step + 1],
            'gripper_indices': env.gripper_indices, 'body_points': points,
            'body_center': np.asarray(body.position), 'body_kind': body.kind_code,
            'rollout_id': rollout_id, 'step': step,
        })
    return tuples


def collect_episode(config, control_config, predictor, seed, shard_index, episode_index):
    """One on-policy episode: (tuples, description for the shard metadata)."""
    from garment_insertion_ros.sim.env import InsertionEnv
    scene_seed, reset_seed = np.random.SeedSequence([int(seed), shard_index, episode_index]).generate_state(2)
    scene = episode_scene(config, np.random.default_rng(int(scene_seed)))
    task = task_from_scene(scene, scene.name)
    controller = ExploringController(MPCController(task, control_config, predictor), config.explore)
    rollout_id = shard_index * 10000 + episode_index
    with InsertionEnv(scene) as env:
        result = run_episode(env, controller, task, control_config, int(reset_seed), record=True)
        tuples = episode_tuples(env, result, rollout_id)
    info = {'rollout_id': rollout_id, 'body': scene.body.to_dict(), 'description': scene.description,
            'target_depth': scene.task.target_depth, 'success': bool(result.success), 'end': result.failure or 'success',
            'moves': result.moves, 'tuples': len(tuples)}
    return tuples, info


def collect_shard(config, control_config, predictor, seed, shard_index, count):
    """Exactly ``count`` tuples from as many episodes as it takes: (arrays dict, metadata dict)."""
    collected, episodes = [], []
    episode_index, empty_in_a_row = 0, 0
    while len(collected) < count:
        tuples, info = collect_episode(config, control_config, predictor, seed, shard_index, episode_index)
        episode_index += 1
        empty_in_a_row = 0 if tuples else empty_in_a_row + 1
        if empty_in_a_row >= MAX_EMPTY_EPISODES:
            raise RuntimeError(f'shard {shard_index}: {MAX_EMPTY_EPISODES} episodes in a row gave no usable move '
                               f'(last: {info["end"]}); check the on-policy config and the checkpoint')
        collected += tuples[:count - len(collected)]
        episodes.append(info)
    arrays = {key: np.stack([t[key] for t in collected]) for key in collected[0]}
    metadata = {'seed': int(seed), 'shard_index': shard_index, 'objects': 'onpolicy', 'tuples': count,
                'body_kinds': list(bodies.BODY_KINDS), 'rollouts': episodes, 'config': config.to_dict(),
                'units': 'normalised (opening radius 1)'}
    return arrays, metadata
