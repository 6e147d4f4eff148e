"""Realistic RGB-D frames of the simulator's scenes: what a RealSense-class camera at the scene's camera
pose would deliver, for the perception tests, the accuracy bench and perception in the closed loop.

The scene is rendered by the simulator's own camera (PyBullet TinyRenderer, ``sim.camera.render``) at
``level.supersample`` times the resolution, without noise. From that rendering:

* shading: the renderer's light factor per pixel (rendered colour / the object's flat colour);
* albedo: the garment's look (``appearance.GarmentLook``) at the cloth's own coordinates, found per
  pixel from the two nearest cloth nodes (column = around the opening, row = across the band), so
  stripes stay on their piece of cloth; a skin tone on the body; the yellow grippers;
* a floor / wall ``level.background_m`` behind the camera's view where nothing was hit;
* then ``sensor.capture`` (anti-aliasing, flying pixels, noise, dropout, quantisation).

``fine_render`` does the rendering once; ``compose`` makes a frame of any look and level from it (the
accuracy bench shows one scene state in every garment look and artefact level).

Returns a ``sim.camera.CameraFrame`` (rgb, depth m, segmentation, intrinsics, world_T_camera, scale) like
``InsertionEnv.render()``.
"""
import dataclasses
import functools

import numpy as np

from garment_insertion_ros.sim import camera
from garment_insertion_ros.sim.bodies import BODY_COLOUR
from garment_insertion_ros.sim.world import GRIPPER_COLOUR, RING_COLOUR, SEG_BACKGROUND, SEG_BODY, SEG_GARMENT, SEG_GRIPPER

from .appearance import (GRIPPER_RGB, SKIN_TONES, background_albedo, background_depth, garment_look,
                         skin_albedo)
from .sensor import artefact_level, capture

_FLAT_COLOURS = {SEG_GARMENT: RING_COLOUR[:3], SEG_BODY: BODY_COLOUR[:3], SEG_GRIPPER: GRIPPER_COLOUR[:3]}


def render_realistic(env, level='realistic', garment='red', skin=SKIN_TONES[0], rng=None, before_garment=False,
                     camera_spec=None):
    """A realistic CameraFrame of ``env``'s (an InsertionEnv after reset) scene camera, or of ``camera_spec``
    (a CameraSpec, e.g. one of the scene's ``extra_cameras``); ``before_garment``: of the body alone
    (``fine_render_before_garment``)."""
    level = artefact_level(level)
    render = fine_render_before_garment if before_garment else fine_render
    return compose(render(env, level.supersample, camera_spec), level, garment, skin, rng)


@dataclasses.dataclass
class FineRender:
    """One supersampled, noise-free rendering of a scene and what every look and level is composed from."""
    spec: object               # the scene's CameraSpec (sensor resolution)
    supersample: int
    depth: np.ndarray          # (kH*kW,) metres, 0 = nothing hit
    labels: np.ndarray         # (kH*kW,) segmentation classes
    shading: np.ndarray        # (kH*kW,) the renderer's light factor
    rays: np.ndarray           # (kH*kW, 3) camera rays with z = 1
    cloth_uv: tuple            # (u, v) of the garment pixels (labels == SEG_GARMENT, depth > 0)
    world_T_camera: np.ndarray
    scale: float


def fine_render(env, supersample=3, camera_spec=None):
    """Render ``env``'s camera (or ``camera_spec``) at ``supersample`` times its resolution (see the module
    docstring)."""
    world = env._require()
    return _fine_render(env, world.client, camera.classes_for(world), supersample, camera_spec)


def fine_render_before_garment(env, supersample=3, camera_spec=None):
    """The same rendering of the body alone (``InsertionEnv.body_alone``): before the garment came in."""
    with env.body_alone() as (client, classes):
        return _fine_render(env, client, classes, supersample, camera_spec)


def _fine_render(env, client, classes, supersample, camera_spec=None):
    spec = env.scene.camera if camera_spec is None else camera_spec
    fine_spec = dataclasses.replace(spec, width=spec.width * supersample, height=spec.height * supersample,
                                    depth_noise_m=0.0, dropout=0.0)
    fine = camera.render(client, fine_spec, env.scene.scale, classes)
    rays = _rays(fine_spec.intrinsics())
    depth = fine.depth.astype(np.float64).ravel()
    labels = fine.segmentation.ravel()
    shading = np.zeros(len(depth))
    rendered = fine.rgb.reshape(-1, 3)
    for segment, flat in _FLAT_COLOURS.items():
        mine = labels == segment
        shading[mine] = _shading(rendered[mine], flat)
    garment = np.flatnonzero((labels == SEG_GARMENT) & (depth > 0))
    uv = _cloth_coordinates(env, fine, depth[garment, None] * rays[garment])
    return FineRender(spec, supersample, depth, labels, shading, rays, uv, fine.world_T_camera, fine.scale)


def compose(fine, level='realistic', garment='red', skin=SKIN_TONES[0], rng=None):
    """The CameraFrame a camera with ``level``'s artefacts delivers of a FineRender, with the garment's
    look and the skin tone."""
    level = artefact_level(level)
    if level.supersample != fine.supersample:
        raise ValueError(f'level {level.name} needs supersample {level.supersample}, the rendering has '
                         f'{fine.supersample}')
    rng = np.random.default_rng(0) if rng is None else rng
    spec, k = fine.spec, fine.supersample
    width, height = spec.width * k, spec.height * k
    depth, labels, rays = fine.depth.copy(), fine.labels.copy(), fine.rays
    colour = np.zeros((len(depth), 3))
    contrast = level.texture_contrast
    for segment in _FLAT_COLOURS:
        mine = np.flatnonzero((labels == segment) & (depth > 0))
        if not len(mine):
            continue
        if segment == SEG_GARMENT:
            albedo = garment_look(garment).albedo(*fine.cloth_uv, contrast)
        elif segment == SEG_BODY:
            albedo = skin_albedo(depth[mine, None] * rays[mine], skin, contrast)
        else:
            albedo = np.broadcast_to(np.asarray(GRIPPER_RGB, np.float64), (len(mine), 3))
        colour[mine] = albedo * fine.shading[mine, None]
    if level.background_m > 0:
        behind, behind_colour = _background(_fine_intrinsics(spec, k), level.background_m, contrast)
        fill = ~(depth > 0) & np.isfinite(behind) & (behind < spec.far_m)
        depth[fill] = behind[fill]
        colour[fill] = behind_colour[fill]
        labels = np.where(fill, SEG_BACKGROUND, labels)
    images = capture(colour.reshape(height, width, 3), depth.reshape(height, width), labels.reshape(height, width),
                     level, rng)
    return camera.CameraFrame(images.rgb, images.depth, images.labels.astype(np.int32), spec.intrinsics(),
                              fine.world_T_camera, fine.scale)


def _fine_intrinsics(spec, k):
    return dataclasses.replace(spec, width=spec.width * k, height=spec.height * k).intrinsics()


@functools.lru_cache(maxsize=8)
def _rays(intrinsics):
    """Camera rays (z = 1) of every pixel of a camera (intrinsics tuple), row-major."""
    fx, fy, cx, cy, width, height = intrinsics
    v, u = np.mgrid[0:height, 0:width]
    return np.stack([(u.ravel() - cx) / fx, (v.ravel() - cy) / fy, np.ones(u.size)], axis=1)


@functools.lru_cache(maxsize=8)
def _background(intrinsics, background_m, contrast):
    """Depth and colour of the floor / wall per pixel of a camera; the same for every frame."""
    rays = _rays(intrinsics)
    behind = background_depth(rays, background_m)
    finite = np.isfinite(behind)
    colour = np.zeros((len(rays), 3))
    colour[finite] = 0.8 * background_albedo(behind[finite, None] * rays[finite], contrast)
    return behind, colour


def _shading(rendered, flat):
    """The renderer's light factor: rendered colour over the object's flat colour (channels > 0.2)."""
    flat = np.asarray(flat, np.float64)
    used = flat > 0.2
    return (rendered[:, used] / (255.0 * flat[used])).mean(axis=1)


def _cloth_coordinates(env, frame, points_camera):
    """(u, v) of garment pixels: u around the opening in [0, 1) (the cloth column), v across the band
    in [0, 1] (the row), interpolated between the two nearest cloth nodes."""
    ring = env.scene.ring
    nodes = env.node_positions() * env.scene.scale
    camera_T_world = np.linalg.inv(frame.world_T_camera)
    nodes = nodes @ camera_T_world[:3, :3].T + camera_T_world[:3, 3]
    index = np.arange(len(nodes))
    columns, rows = index % ring.columns, index // ring.columns
    # Squared distances by the expansion |p|^2 - 2 p.n + |n|^2: one matrix product for all pixels.
    squared = ((points_camera ** 2).sum(1)[:, None] - 2 * points_camera @ nodes.T + (nodes ** 2).sum(1)[None])
    nearest = np.argpartition(squared, 1, axis=1)[:, :2]
    weights = 1.0 / np.sqrt(np.maximum(np.take_along_axis(squared, nearest, axis=1), 1e-12))
    angles = 2 * np.pi * columns[nearest] / ring.columns
    u = np.arctan2((weights * np.sin(angles)).sum(1), (weights * np.cos(angles)).sum(1)) / (2 * np.pi)
    v = (weights * rows[nearest]).sum(1) / weights.sum(1) / max(ring.rows - 1, 1)
    return u % 1.0, v
