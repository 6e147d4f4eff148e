"""The scarf with perception in the loop and more cameras (results/perception/README.md, "cameras beside the head
for the scarf"):
the offline perception observer, where the ring centre line (``ring_points``) also takes the band pixels of
extra cameras beside the head, each run through the same segmentation, depth gate and depth trust as the
scene camera's frame and moved into that camera's frame. It was run on top of fe034b2 with that selection of
the band's pixels written out here; it is ``opening.trusted_band_points`` now, which this calls.

    PYTHONPATH=. .venv/bin/python results/perception/multiview/multiview.py VIEWS SCENARIO TRIALS PART PARTS

VIEWS: 'none' (as shipped) or a comma list of side cameras out of px, mx, py, my (a camera 0.7 m away on
+x, -x, +y or -y, level with the head's centre, looking at it) with a width suffix (e.g. px,mx@320 at
320 x 240; default the scene camera's size). PART/PARTS: this process runs trials PART, PART+PARTS, ...
of ``--trials TRIALS --seed 0`` (MPC, shipped ARGCN, 512 candidates); success from the ground truth.
"""
import dataclasses
import sys

import numpy as np

from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.perception import opening as opening_module
from garment_insertion_ros.perception.depth_gate import garment_depth_gate
from garment_insertion_ros.perception.geometry import Intrinsics, transform_points
from garment_insertion_ros.perception.segmentation import colour_mask, depth_discontinuities, garment_mask, to_hsv
from garment_insertion_ros.perception.sim_frames import render_realistic
from garment_insertion_ros.perception.sim_observer import SimObserver

views_arg, scenario, trials, part, parts = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
width = None
if '@' in views_arg:
    views_arg, width = views_arg.split('@')
    width = int(width)
VIEWS = [] if views_arg == 'none' else views_arg.split(',')
DIRECTIONS = {'px': (1, 0), 'mx': (-1, 0), 'py': (0, 1), 'my': (0, -1)}
EXTRA = []          # band points of the extra views, in the scene camera's frame (metres), for this frame
STATS = {'frames': 0, 'extra_points': [], 'ring_frames': 0}


def side_camera(spec, name, scale):
    dx, dy = DIRECTIONS[name]
    distance = 0.7 / scale
    fields = dict(position=(dx * distance, dy * distance, 0.0), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0))
    if width:
        fields.update(width=width, height=width * 3 // 4)
    return dataclasses.replace(spec, **fields)


def band_points(pipeline, frame, grippers_world_m):
    """The garment pixels of one frame that perception would trust, back-projected (camera frame, metres)."""
    garment = pipeline.config.garment
    camera_T_world = np.linalg.inv(frame.world_T_camera)
    grippers = transform_points(grippers_world_m, camera_T_world)
    hsv = to_hsv(frame.rgb)
    depth = frame.depth
    coloured = colour_mask(hsv, garment.colour)
    gate = garment_depth_gate(depth, coloured, garment, grippers, None)
    mask = garment_mask(hsv, depth, garment.colour, gate, garment.closing_px)
    depth_config = pipeline.config.depth
    trust = opening_module.DepthTrust(~depth_discontinuities(depth, depth_config.jump_m, depth_config.jump_ratio),
                                      depth_config)
    return opening_module.trusted_band_points(depth, mask, Intrinsics.from_any(frame.intrinsics), trust)


_shipped_ring_centre_line = opening_module.ring_centre_line


def ring_centre_line_with_views(depth, garment, intrinsics, config, trust=opening_module.DepthTrust()):
    """``opening.ring_centre_line`` with the extra views' band points added before the sector medians."""
    if not EXTRA or not len(EXTRA[0]):
        return _shipped_ring_centre_line(depth, garment, intrinsics, config, trust)
    points = np.concatenate([opening_module.trusted_band_points(depth, garment, intrinsics, trust), EXTRA[0]])
    STATS['ring_frames'] += 1
    if len(points) >= config.min_points:
        points = opening_module.remove_ring_outliers(opening_module.filter_cloud(points, config), config)
    opening_module._require_points(points, config, 'ring')
    centre_line = opening_module.angular_bin_medians(points, 4 * config.num_points)
    opening_module._require_points(centre_line, config, 'ring centre-line')
    return centre_line


opening_module.ring_centre_line = ring_centre_line_with_views


class MultiViewObserver(SimObserver):
    def _observe(self, env):
        EXTRA.clear()
        if VIEWS and self.body is not None:
            scale = env.scene.scale
            spec = env.scene.camera
            grippers = np.asarray(env.gripper_positions(), np.float64) * scale
            pooled = []
            try:
                for name in VIEWS:
                    env.scene.camera = side_camera(spec, name, scale)
                    frame = render_realistic(env, self.level, self.look, self.skin, self.rng)
                    points = band_points(self.pipeline, frame, grippers)
                    pooled.append(transform_points(points, frame.world_T_camera))    # world, metres
            finally:
                env.scene.camera = spec
            top_T_world = np.linalg.inv(_scene_camera_pose(env))
            world = np.concatenate(pooled) if pooled else np.zeros((0, 3))
            EXTRA.append(transform_points(world, top_T_world))
            STATS['extra_points'].append(len(world))
        STATS['frames'] += 1
        observation, refusal = super()._observe(env)
        if observation is not None and 'log' in sys.argv[6:]:
            from garment_insertion_ros.perception.ordering import resample_between_anchors
            truth = env.opening_points()
            resampled = resample_between_anchors(truth, len(truth), env.gripper_indices, observation.grippers)
            mm = env.scene.scale * 1000
            same = np.linalg.norm(observation.opening - resampled, axis=1) * mm
            near = np.linalg.norm(observation.opening[:, None] - truth[None], axis=2).min(1) * mm
            source = [k for k, v in self.stats['sources'].items() if v != LAST_SOURCES.get(k, 0)]
            LAST_SOURCES.clear(); LAST_SOURCES.update(self.stats['sources'])
            print(f'  obs {self.observations:2d} {source} same-index median {np.median(same):5.1f} max {same.max():5.1f}'
                  f' near median {np.median(near):5.1f} max {near.max():5.1f} strain {env.world.max_strain():.2f}', flush=True)
        return observation, refusal


LAST_SOURCES = {}


def _scene_camera_pose(env):
    from garment_insertion_ros.sim import camera
    return camera.optical_pose(env.scene.camera, env.scene.scale)


evaluate.observer_for = lambda observation, seed, max_lost_frames: MultiViewObserver(
    seed=seed, max_lost_frames=max_lost_frames)
config = load_control_config()
specs = evaluate.build_specs(evaluate.resolve_scenarios(scenario), ['mpc'], trials, 0, None, config,
                             record_trials=0, observations=('perception',))
evaluate._init_worker()
for spec in specs[part::parts]:
    row = evaluate.run_trial(spec)
    print(f"TRIAL {row['trial']} success {int(row['success'])} failure {row['failure']} steps {row['steps']} "
          f"min_clearance_mm {1000 * row['min_clearance_m']:.1f} violations {row['robot_caused_clearance_violations']} "
          f"sources {row['perception']['sources']} refused {row['perception']['refused']}", flush=True)
extra = STATS['extra_points']
print('frames', STATS['frames'], 'ring frames with views', STATS['ring_frames'],
      'extra band points per frame (median)', int(np.median(extra)) if extra else 0)
