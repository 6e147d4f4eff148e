"""``garment-insertion bench perception-accuracy``: how well perception finds the opening and the body on
realistic frames (``sim_frames.py``) of the simulator's scenes, per scene, artefact level (clean /
realistic / harsh) and garment look (red, blue, green, striped, two_tone), against the simulator's
ground truth.

Frames: per scene, ``--episodes`` episodes (reset with seeds ``seed``, ``seed + 1``, ...) of ``--steps``
frames, the grippers stepping by the task's delta along its axis between frames (the opening goes onto
the body), each frame shown in every look and level. The pipeline runs as the node runs it: the grippers'
positions and indices known (anchors, depth gate), the body captured from an episode's first frame; the
shipped colour ranges for the red garment, the others learned from that first frame
(``PerceptionPipeline.calibrate_garment``, the node's ``~/calibrate_garment``).

Row figures:

* opening: per frame, the mean distance of the N_o points to the true opening (the band's centre line,
  densified); ``median_error_mm`` / ``p90_error_mm`` over the frames with an output, ``gross_frames``
  those above 30 mm, ``no_output_frames`` those the pipeline refused (``failures`` by reason);
* body: per captured body cloud, each point's distance to the true body surface (densely sampled),
  over the points whose nearest true surface point the camera sees (not hidden behind the body itself or
  the garment: the extruded far side is a model, not a measurement); ``body_mean_error_mm``,
  ``body_p90_error_mm``, and ``body_all_mean_error_mm`` over all points.
"""
import time

import numpy as np

from .appearance import GARMENT_NAMES, SKIN_TONES
from .config import PerceptionConfig
from .errors import PerceptionError
from .geometry import transform_points
from .sensor import LEVEL_NAMES, LEVELS

HELP = 'perception accuracy on realistic frames of the scenes: opening and body error per artefact level and garment'
SCENARIOS = ('gown_head', 'scarf_head', 'sleeve_hand', 'jacket_hand')
GROSS_MM = 30.0
VISIBLE_TOLERANCE_M = 0.004     # a true surface point within this of the rendered depth at its pixel is seen


def add_arguments(parser):
    parser.add_argument('--scenarios', default=','.join(SCENARIOS), help='comma list of scene names')
    parser.add_argument('--levels', default=','.join(LEVEL_NAMES), help='comma list of artefact levels')
    parser.add_argument('--garments', default='red,blue,striped,two_tone',
                        help=f'comma list of garment looks ({", ".join(GARMENT_NAMES)})')
    parser.add_argument('--episodes', type=int, default=2, help='episodes per scene (default 2)')
    parser.add_argument('--steps', type=int, default=6, help='frames per episode (default 6)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the first episode')
    parser.add_argument('--config', default=None, help='perception YAML (default config/perception.yaml)')


def run(args):
    config = PerceptionConfig.from_yaml(args.config)
    rows = []
    for scenario in _names(args.scenarios):
        rows += scene_rows(scenario, _names(args.levels), _names(args.garments), args.episodes, args.steps,
                           args.seed, config)
    for row in rows:
        print('  '.join(f'{key}={_short(value)}' for key, value in row.items()), flush=True)
    return rows


def _names(text):
    return [name.strip() for name in text.split(',') if name.strip()]


def scene_rows(scenario, levels, garments, episodes, steps, seed, config):
    """One row per (level, garment) of one scene (see the module docstring)."""
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.scene import load_scene
    from .pipeline import PerceptionPipeline
    from .sim_frames import compose, fine_render

    scene = load_scene(scenario)
    env = InsertionEnv(scene)
    truth_surface = dense_body_surface(scene.body, 40000) * scene.scale
    cases = [(level, garment) for level in levels for garment in garments]
    records = {case: _Record() for case in cases}
    started = time.perf_counter()
    try:
        for episode in range(episodes):
            env.reset(seed + episode)
            pipelines = {}
            axis_step = np.asarray(scene.task.axis_direction, float) * scene.task.delta
            for step in range(steps):
                if step:
                    env.move_grippers(env.gripper_positions() + axis_step)
                fine = fine_render(env, LEVELS[levels[0]].supersample)
                camera_T_world = np.linalg.inv(fine.world_T_camera)
                opening_truth = transform_points(env.opening_points() * scene.scale, camera_T_world)
                grippers = transform_points(env.gripper_positions() * scene.scale, camera_T_world)
                anchors = (env.gripper_indices, grippers)
                for case_index, (level, garment) in enumerate(cases):
                    rng = np.random.default_rng([seed + episode, step, case_index])
                    frame = compose(fine, level, garment, SKIN_TONES[(seed + episode) % len(SKIN_TONES)], rng)
                    record = records[(level, garment)]
                    if step == 0:
                        pipelines[(level, garment)] = pipeline = PerceptionPipeline(config)
                        try:
                            if garment != 'red':
                                pipeline.calibrate_garment(frame.rgb, frame.depth, frame.intrinsics, grippers)
                            body = pipeline.capture_body(frame.rgb, frame.depth, frame.intrinsics)
                        except PerceptionError as error:
                            record.fail('body: ' + getattr(error, 'reason', type(error).__name__))
                        else:
                            record.body(body, truth_surface @ camera_T_world[:3, :3].T + camera_T_world[:3, 3],
                                        fine)
                    pipeline = pipelines[(level, garment)]
                    try:
                        result = pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors)
                    except PerceptionError as error:
                        record.fail(getattr(error, 'reason', type(error).__name__))
                        continue
                    record.opening(result.opening, opening_truth)
    finally:
        env.close()
    wall_s = time.perf_counter() - started
    return [records[(level, garment)].row(scenario, level, garment, 'shipped' if garment == 'red' else 'calibrated',
                                         wall_s / len(cases)) for level, garment in cases]


class _Record:
    def __init__(self):
        self.errors, self.failures = [], {}
        self.body_visible, self.body_all = [], []

    def fail(self, reason):
        self.failures[reason] = self.failures.get(reason, 0) + 1

    def opening(self, opening, truth):
        dense = _densify_closed(truth, 50)
        to_curve = np.linalg.norm(opening[:, None] - dense[None], axis=2).min(axis=1)
        self.errors.append(float(to_curve.mean() * 1e3))

    def body(self, body, surface_camera, fine):
        nearest, error = nearest_points(body, surface_camera)
        seen = visible_points(surface_camera, fine)[nearest]
        self.body_all.extend((error * 1e3).tolist())
        self.body_visible.extend((error[seen] * 1e3).tolist())

    def row(self, scenario, level, garment, colours, wall_s):
        errors = np.array(self.errors)
        frames = len(errors) + sum(v for k, v in self.failures.items() if not k.startswith('body'))
        row = {'bench': 'perception_accuracy', 'scenario': scenario, 'artefacts': level, 'garment': garment,
               'colour_ranges': colours, 'frames': frames,
               'median_error_mm': _stat(np.median, errors), 'p90_error_mm': _stat(lambda e: np.percentile(e, 90), errors),
               'max_error_mm': _stat(np.max, errors), 'gross_frames': int(np.sum(errors > GROSS_MM)),
               'no_output_frames': frames - len(errors), 'failures': dict(self.failures),
               'body_mean_error_mm': _stat(np.mean, np.array(self.body_visible)),
               'body_p90_error_mm': _stat(lambda e: np.percentile(e, 90), np.array(self.body_visible)),
               'body_all_mean_error_mm': _stat(np.mean, np.array(self.body_all)),
               'body_visible_share': (len(self.body_visible) / len(self.body_all)) if self.body_all else None,
               'wall_s': wall_s}
        return row


def nearest_points(points, reference, chunk=64):
    """Index of the nearest ``reference`` point and the distance to it, per point (chunked: the
    reference may hold tens of thousands of points)."""
    reference_sq = (reference ** 2).sum(axis=1)
    indices, distances = [], []
    for start in range(0, len(points), chunk):
        part = points[start:start + chunk]
        squared = (part ** 2).sum(axis=1)[:, None] - 2 * part @ reference.T + reference_sq[None]
        index = squared.argmin(axis=1)
        indices.append(index)
        distances.append(np.linalg.norm(part - reference[index], axis=1))
    return np.concatenate(indices), np.concatenate(distances)


def _stat(function, values):
    return float(function(values)) if len(values) else None


def visible_points(points_camera, fine):
    """Which (N,3) camera-frame points the noise-free rendering shows: on a body pixel, at its depth."""
    fx, fy, cx, cy, width, height = _fine_intrinsics(fine)
    z = points_camera[:, 2]
    u = np.round(points_camera[:, 0] * fx / z + cx).astype(int)
    v = np.round(points_camera[:, 1] * fy / z + cy).astype(int)
    inside = (z > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    index = np.where(inside, v * width + u, 0)
    from garment_insertion_ros.sim.world import SEG_BODY
    return inside & (fine.labels[index] == SEG_BODY) & (np.abs(fine.depth[index] - z) < VISIBLE_TOLERANCE_M)


def _fine_intrinsics(fine):
    k = fine.supersample
    spec = fine.spec
    fx, fy, _, _, width, height = spec.intrinsics()
    return fx * k, fy * k, (width * k - 1) / 2, (height * k - 1) / 2, width * k, height * k


def dense_body_surface(spec, count, seed=0):
    """(count, 3) points on a body's surface, area-weighted at random (normalised units): dense enough
    that the distance to the nearest of them is the distance to the surface within about a millimetre."""
    from garment_insertion_ros.sim.primitives import contains, project_to_surface
    rng = np.random.default_rng(seed)
    vertices, triangles, part = spec.world_mesh()
    corners = vertices[triangles]
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    picked = rng.choice(len(triangles), size=count, p=areas / areas.sum())
    a, b = rng.random(count), rng.random(count)
    flip = a + b > 1
    a[flip], b[flip] = 1 - a[flip], 1 - b[flip]
    c = corners[picked]
    points = c[:, 0] + a[:, None] * (c[:, 1] - c[:, 0]) + b[:, None] * (c[:, 2] - c[:, 0])
    if spec.mesh_path:
        return points
    placed = spec.world_primitives()
    owner = part[picked]
    for index, primitive in enumerate(placed):
        points[owner == index] = project_to_surface(primitive, points[owner == index])
    keep = np.ones(len(points), bool)
    for index, primitive in enumerate(placed if len(placed) > 1 else []):
        keep &= ~((owner != index) & contains(primitive, points))
    return points[keep]


def _densify_closed(points, per_segment):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def _short(value):
    if isinstance(value, float):
        return f'{value:.3g}'
    if isinstance(value, dict):
        return '{' + ', '.join(f'{k}: {_short(v)}' for k, v in value.items()) + '}'
    return str(value)
