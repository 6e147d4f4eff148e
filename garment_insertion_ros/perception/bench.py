"""``garment-insertion bench perception``: time per frame at 320x240 and 640x480 (goal < 15 ms at
320x240), opening error against ground truth at a 0.15 m opening radius, and the MLS filter against
PCL's ``pcl_mls_smoothing`` on the same clouds. Returns a list of row dicts (one per measurement).

Frames come from the synthetic ray caster (``synthetic.py``): the sim's red cloth band (radius 0.15 m,
band 0.03 m) 0.55 m below the camera, tilted and shifted frame to frame, a head behind it, the two yellow
grippers on it, 1 mm depth noise and 1 % dropped depth pixels. ``--scene NAME`` (repeatable) adds rows
measured on the simulator's own camera (``InsertionEnv.render()``) over short episodes.
"""
from dataclasses import replace
import os
import subprocess
import time

import numpy as np

from . import pcl_reference
from .config import PerceptionConfig
from .errors import PerceptionError
from .geometry import transform_points
from .mls import mls_smooth
from .opening import contour_points, find_opening_contours
from .pipeline import PerceptionPipeline
from .segmentation import colour_mask, garment_mask, to_hsv, with_touching_occluders
from .synthetic import GRIPPER_RGB, Band, Sphere, render

HELP = ('perception: ms/frame at 320x240 and 640x480, opening error vs ground truth, '
        'MLS vs pcl_mls_smoothing')
RESOLUTIONS = ((320, 240), (640, 480))
OPENING_RADIUS = 0.15
GOAL_MS = 15.0


def add_arguments(parser):
    parser.add_argument('--frames', type=int, default=60, help='timed frames per resolution (default 60)')
    parser.add_argument('--config', default=None, help='perception YAML (default config/perception.yaml)')
    parser.add_argument('--scene', action='append', default=None,
                        help="also measure on this sim scene's camera (repeatable), if the sim provides it")
    parser.add_argument('--episodes', type=int, default=3, help='sim episodes per scene (default 3)')
    parser.add_argument('--steps', type=int, default=4, help='frames per sim episode (default 4)')


def synthetic_bands(count):
    """A ring moving a little from frame to frame: shifted, tilted, turned."""
    return [Band(centre=(0.01 * np.sin(k), 0.01 * np.cos(k), 0.55), axis=(0.1 * np.sin(0.7 * k), 0.05, 1.0),
                 semi_axes=(OPENING_RADIUS, 0.95 * OPENING_RADIUS), height=0.2 * OPENING_RADIUS, angle=0.2 * k)
            for k in range(count)]


def synthetic_frame(band, width, height, seed):
    grippers = [Sphere(tuple(point), 0.05 * OPENING_RADIUS, GRIPPER_RGB) for point in band.curve(2)]
    return render([band, Sphere((0.0, 0.0, 0.8), 0.09)] + grippers, width, height, depth_noise_std=0.001,
                  dropout=0.01, seed=seed)


def curve_error_mm(points, band):
    distances = np.linalg.norm(points[:, None] - band.curve(4000)[None], axis=2).min(axis=1)
    return distances.mean() * 1e3, distances.max() * 1e3


def frame_rows(config, frame_count):
    rows = []
    bands = synthetic_bands(min(10, frame_count))   # distinct frames, cycled
    for width, height in RESOLUTIONS:
        frames = [synthetic_frame(band, width, height, seed) for seed, band in enumerate(bands)]
        for contour in ('midline', 'inner'):
            cfg = PerceptionConfig.from_dict({}, {'garment': vars(config.garment), 'body': vars(config.body),
                                                  'opening': vars(config.opening) | {'contour': contour}})
            pipeline = PerceptionPipeline(cfg)
            errors, totals, cpu_totals, stages, sources = [], [], [], {}, set()
            for index in range(frame_count + 3):
                frame = frames[index % len(frames)]
                start, cpu_start = time.perf_counter(), time.process_time()
                result = pipeline.process(frame.rgb, frame.depth, frame.intrinsics)
                elapsed = (time.perf_counter() - start) * 1e3
                if index < 3:   # warm-up: first calls pay for imports and allocations
                    continue
                totals.append(elapsed)
                cpu_totals.append((time.process_time() - cpu_start) * 1e3)
                for stage, value in result.timings_ms.items():
                    stages.setdefault(stage, []).append(value)
                errors.append(curve_error_mm(result.opening, bands[index % len(frames)]))
                sources.add(result.source)
            errors = np.array(errors)
            rows.append({
                'bench': 'frame', 'resolution': f'{width}x{height}', 'contour': contour,
                'frames': len(totals), 'median_ms': float(np.median(totals)),
                'p95_ms': float(np.percentile(totals, 95)), 'min_ms': float(np.min(totals)),
                # CPU time of this process (all its threads): less sensitive to other load on a shared machine.
                'cpu_median_ms': float(np.median(cpu_totals)), 'load_average_1min': os.getloadavg()[0],
                'stage_median_ms': {stage: float(np.median(v)) for stage, v in stages.items() if stage != 'total'},
                'goal_ms': GOAL_MS if (width, height) == (320, 240) else None,
                'opening_radius_m': OPENING_RADIUS,
                'mean_error_mm': float(errors[:, 0].mean()), 'max_error_mm': float(errors[:, 1].max()),
                'error_metric': 'distance of the N_o points to the band centre line (the sim ground truth)',
                'sources': sorted(sources),
            })
    return rows


def mls_clouds(config):
    """(name, points, distance-to-truth function) triples: a noisy plane, sphere and opening contour."""
    rng = np.random.default_rng(11)
    xy = rng.uniform(-0.1, 0.1, (2000, 2))
    plane = np.column_stack([xy, 0.5 + rng.normal(0.0, 0.002, 2000)])
    directions = rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    sphere = directions * (0.1 + rng.normal(0.0, 0.002, 2000))[:, None] + np.array([0.0, 0.0, 0.6])
    band = synthetic_bands(1)[0]
    frame = synthetic_frame(band, 640, 480, seed=0)
    garment_cfg = config.garment
    hsv = to_hsv(frame.rgb)
    mask = garment_mask(hsv, frame.depth, garment_cfg.colour, garment_cfg.depth_range_m, garment_cfg.closing_px)
    topology = with_touching_occluders(mask, colour_mask(hsv, garment_cfg.occluders))
    hole = find_opening_contours(topology, config.opening).hole
    raw = replace(config.opening, depth_window_px=0)   # raw depths: no along-contour median
    contour = contour_points(frame.depth, mask, hole, frame.intrinsics, raw)
    far_rim = band.curve(4000, offset=band.height / 2)
    return [
        ('noisy_plane', plane, lambda p: np.abs(p[:, 2] - 0.5)),
        ('noisy_sphere', sphere, lambda p: np.abs(np.linalg.norm(p - [0.0, 0.0, 0.6], axis=1) - 0.1)),
        ('opening_contour_640x480', contour,
         lambda p: np.linalg.norm(p[:, None] - far_rim[None], axis=2).min(axis=1)),
    ]


def _timed(function, repeats=5):
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append((time.perf_counter() - start) * 1e3)
    return result, float(np.median(times))


def mls_rows(config):
    rows = []
    radius = config.opening.mls_radius_m
    for name, points, truth_distance in mls_clouds(config):
        ours, ours_ms = _timed(lambda: mls_smooth(points, radius, 2, 'surface'))
        row = {'bench': 'mls_vs_pcl', 'cloud': name, 'points': len(points), 'radius_m': radius, 'order': 2,
               'ours_ms': ours_ms, 'rms_input_mm': _rms_mm(truth_distance(points)),
               'rms_ours_mm': _rms_mm(truth_distance(ours))}
        if name.startswith('opening'):
            curve, curve_ms = _timed(lambda: mls_smooth(points, radius, 2, 'curve'))
            row |= {'ours_curve_ms': curve_ms, 'rms_ours_curve_mm': _rms_mm(truth_distance(curve))}
        if not pcl_reference.available():
            row['pcl'] = f'{pcl_reference.TOOL} not found (apt-get install pcl-tools); PCL columns left out'
        else:
            try:
                reference, compute_ms, wall_ms = pcl_reference.pcl_mls(points, radius, 2)
            except (OSError, subprocess.SubprocessError, ValueError) as error:
                row['pcl'] = f'{pcl_reference.TOOL} failed: {error}'
            else:
                row |= {'pcl_compute_ms': compute_ms, 'pcl_wall_ms_incl_io': wall_ms, 'pcl_points': len(reference),
                        'rms_pcl_mm': _rms_mm(truth_distance(reference)),
                        'mean_displacement_ours_vs_pcl_mm': _mean_displacement_mm(ours, reference)}
        rows.append(row)
    return rows


def _rms_mm(distances):
    return float(np.sqrt(np.mean(np.square(distances))) * 1e3)


def _mean_displacement_mm(ours, reference):
    """Mean distance between the two outputs: point by point when PCL kept every point (it keeps the
    input order), else from each PCL point to the nearest of ours."""
    if len(ours) == len(reference):
        return float(np.linalg.norm(ours - reference, axis=1).mean() * 1e3)
    return float(np.linalg.norm(reference[:, None] - ours[None], axis=2).min(axis=1).mean() * 1e3)


def sim_episode_frames(env, episodes, steps):
    """(step, frame, true opening, anchors) on the simulator's camera over short episodes: reset with seeds
    0..episodes-1, then the grippers step ``steps - 1`` times by the task's delta along its axis. The
    opening and the anchors (held indices and gripper positions: what the node knows from the robot) are
    in the camera frame, in metres."""
    scene = env.scene
    axis_step = np.asarray(scene.task.axis_direction, float) * scene.task.delta
    for seed in range(episodes):
        env.reset(seed)
        for step in range(steps):
            if step:
                env.move_grippers(env.gripper_positions() + axis_step)
            frame = env.render()
            camera_T_world = np.linalg.inv(frame.world_T_camera)
            truth = transform_points(env.opening_points() * scene.scale, camera_T_world)
            anchors = (env.gripper_indices, transform_points(env.gripper_positions() * scene.scale, camera_T_world))
            yield step, frame, truth, anchors


def sim_rows(config, scene_names, episodes, steps):
    """Per scene: opening error and time per frame on the simulator's own camera over short episodes
    (reset, then the grippers step along the task axis), the tracker seeded with the true ordering at
    each episode's first frame only."""
    try:
        from garment_insertion_ros.sim.env import InsertionEnv
        from garment_insertion_ros.sim.scene import load_scene
    except ImportError as exc:
        return [{'bench': 'sim_frame', 'scene': name, 'status': f'sim camera unavailable: {exc}'}
                for name in scene_names]
    rows = []
    for name in scene_names:
        scene = load_scene(name)
        env = InsertionEnv(scene)
        pipelines = {'free': PerceptionPipeline(config), 'anchored': PerceptionPipeline(config)}
        curve_errors, point_errors, totals, failures, sources = [], {'free': [], 'anchored': []}, [], {}, {}
        try:
            for step, frame, truth, anchors in sim_episode_frames(env, episodes, steps):
                for kind, pipeline in pipelines.items():
                    if step == 0:
                        pipeline.reset(reference_opening=truth)
                    start = time.perf_counter()
                    try:
                        result = pipeline.process(frame.rgb, frame.depth, frame.intrinsics,
                                                  anchors=anchors if kind == 'anchored' else None)
                    except PerceptionError as error:   # counted by reason; the row says how often
                        if kind == 'free':
                            reason = getattr(error, 'reason', type(error).__name__)
                            failures[reason] = failures.get(reason, 0) + 1
                        continue
                    point_errors[kind].append(np.linalg.norm(result.opening - truth, axis=1).mean())
                    if kind == 'free':
                        totals.append((time.perf_counter() - start) * 1e3)
                        sources[result.source] = sources.get(result.source, 0) + 1
                        dense = _densify_closed(truth, 50)
                        curve_errors.append(
                            np.linalg.norm(result.opening[:, None] - dense[None], axis=2).min(axis=1).mean())
        finally:
            env.close()
        row = {'bench': 'sim_frame', 'scene': name, 'scale_m': scene.scale,
               'resolution': f'{scene.camera.width}x{scene.camera.height}',
               'frames': len(totals), 'failures': failures, 'sources': sources}
        if totals:
            row |= {'median_ms': float(np.median(totals)), 'mean_curve_error_mm': float(np.mean(curve_errors) * 1e3),
                    'mean_point_error_mm': float(np.mean(point_errors['free']) * 1e3),
                    'mean_point_error_anchored_mm': float(np.mean(point_errors['anchored']) * 1e3),
                    'error_metric': 'curve: N_o points to the true opening polyline; point: index-wise, ordering '
                                    'seeded from the truth at each episode start; anchored: grasped indices '
                                    'pinned to the gripper positions'}
        rows.append(row)
    return rows


def _densify_closed(points, per_segment):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def run(args):
    config = PerceptionConfig.from_yaml(args.config)
    rows = frame_rows(config, args.frames) + mls_rows(config)
    if args.scene:
        rows += sim_rows(config, args.scene, args.episodes, args.steps)
    for row in rows:
        print('  '.join(f'{key}={_short(value)}' for key, value in row.items()))
    return rows


def _short(value):
    if isinstance(value, float):
        return f'{value:.3g}'
    if isinstance(value, dict):
        return '{' + ', '.join(f'{k}: {_short(v)}' for k, v in value.items()) + '}'
    return str(value)
