"""Synthetic RGB-D frames with known ground truth, for tests and the benchmark (no simulator needed).

A numpy ray caster with a pinhole camera at the origin (optical frame: x right, y down, z forward)
renders analytic shapes into a z-buffer: an elliptical cloth band (a short tube like the sim's ring),
a flat ring or disc, and spheres (a head, the grippers). Depth is the z coordinate in metres; colour is
the object's colour shaded by the viewing angle so that value varies while hue stays put.

With ``level`` (``sensor.LEVELS``: clean, realistic, harsh) the frame is what a real RGB-D camera would
deliver instead: the scene is ray cast at ``level.supersample`` times the resolution, garments carry
their look (``appearance.GarmentLook``: colour, stripes or two tones, a fabric weave on the cloth's own
coordinates), a floor / wall lies ``level.background_m`` behind, and ``sensor.capture`` reduces it to
anti-aliased colour and depth with mixed (flying) pixels at discontinuities, z-dependent noise, dropout.
"""
from dataclasses import dataclass, field

import numpy as np

from .appearance import background_albedo, background_depth, garment_look, skin_albedo
from .geometry import Intrinsics
from .sensor import artefact_level, capture, subpixel_offsets

RING_RGB = (217, 38, 26)       # the sim's RING_COLOUR (0.85, 0.15, 0.1)
BODY_RGB = (64, 115, 217)      # the sim's BODY_COLOUR
GRIPPER_RGB = (242, 204, 26)   # the sim's GRIPPER_COLOUR


def _frame(axis, angle):
    """Orthonormal (e1, e2, n) with n along ``axis`` and e1 turned by ``angle`` about it."""
    n = np.asarray(axis, dtype=np.float64)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = helper - np.dot(helper, n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * e1 + s * e2, -s * e1 + c * e2, n])


@dataclass
class Band:
    """A short tube of elliptical cross-section (semi-axes a, b) and the given height (a thin wall)."""
    centre: tuple
    axis: tuple = (0.0, 0.0, 1.0)
    semi_axes: tuple = (0.15, 0.15)
    height: float = 0.03
    angle: float = 0.0        # rotation of the ellipse about the axis
    colour: tuple = RING_RGB
    look: object = None       # appearance.GarmentLook (or its name) for realistic frames; None: plain colour

    def albedo(self, points, contrast=0.0):
        """(N, 3) RGB of the band at points on it: its look at the cloth coordinates (u around, v across)."""
        if self.look is None:
            return np.broadcast_to(np.asarray(self.colour, np.float64), (len(points), 3))
        local = (np.asarray(points) - np.asarray(self.centre)) @ _frame(self.axis, self.angle).T
        u = np.arctan2(local[:, 1] / self.semi_axes[1], local[:, 0] / self.semi_axes[0]) / (2 * np.pi)
        return garment_look(self.look).albedo(u, local[:, 2] / self.height + 0.5, contrast)

    def curve(self, count, offset=0.0, phase=0.0):
        """``count`` points around the band at height ``offset`` from its middle (0: the centreline),
        at parameter angles phase + 2 pi k / count."""
        basis = _frame(self.axis, self.angle)
        theta = phase + 2 * np.pi * np.arange(count) / count
        local = np.stack([self.semi_axes[0] * np.cos(theta), self.semi_axes[1] * np.sin(theta),
                          np.full(count, offset)], axis=1)
        return np.asarray(self.centre) + local @ basis

    def intersect(self, rays):
        basis = _frame(self.axis, self.angle)
        scale = np.array([1 / self.semi_axes[0], 1 / self.semi_axes[1], 1.0])
        origin = (-np.asarray(self.centre, dtype=np.float64)) @ basis.T
        direction = rays @ basis.T
        o, d = origin * scale, direction * scale
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = 2 * (o[0] * d[:, 0] + o[1] * d[:, 1])
        c = o[0] ** 2 + o[1] ** 2 - 1
        disc = b * b - 4 * a * c
        hit = disc >= 0
        root = np.sqrt(np.where(hit, disc, 0.0))
        best = np.full(len(rays), np.inf)
        with np.errstate(divide='ignore', invalid='ignore'):
            for t in ((-b - root) / (2 * a), (-b + root) / (2 * a)):
                along = origin[2] + t * direction[:, 2]
                ok = hit & (t > 0) & (np.abs(along) <= self.height / 2) & (t < best)
                best = np.where(ok, t, best)
        points_local = origin + np.where(np.isfinite(best), best, 0.0)[:, None] * direction
        normals = (points_local * scale ** 2 * np.array([1, 1, 0])) @ basis
        return best, normals


@dataclass
class FlatRing:
    """A flat elliptical ring in a plane; ``inner=None`` makes it a filled disc."""
    centre: tuple
    axis: tuple = (0.0, 0.0, 1.0)
    outer: tuple = (0.17, 0.17)
    inner: tuple = (0.15, 0.15)
    angle: float = 0.0
    colour: tuple = RING_RGB
    look: object = None       # appearance.GarmentLook (or its name) for realistic frames

    def albedo(self, points, contrast=0.0):
        if self.look is None:
            return np.broadcast_to(np.asarray(self.colour, np.float64), (len(points), 3))
        local = (np.asarray(points) - np.asarray(self.centre)) @ _frame(self.axis, self.angle).T
        u = np.arctan2(local[:, 1], local[:, 0]) / (2 * np.pi)
        radial = np.hypot(local[:, 0] / self.outer[0], local[:, 1] / self.outer[1])
        inner = 0.0 if self.inner is None else self.inner[0] / self.outer[0]
        return garment_look(self.look).albedo(u, (radial - inner) / max(1 - inner, 1e-9), contrast)

    def curve(self, count, phase=0.0):
        basis = _frame(self.axis, self.angle)
        theta = phase + 2 * np.pi * np.arange(count) / count
        local = np.stack([self.inner[0] * np.cos(theta), self.inner[1] * np.sin(theta), np.zeros(count)], axis=1)
        return np.asarray(self.centre) + local @ basis

    def intersect(self, rays):
        basis = _frame(self.axis, self.angle)
        normal = basis[2]
        with np.errstate(divide='ignore', invalid='ignore'):
            t = np.dot(self.centre, normal) / (rays @ normal)
        local = (t[:, None] * rays - np.asarray(self.centre)) @ basis.T
        outer = (local[:, 0] / self.outer[0]) ** 2 + (local[:, 1] / self.outer[1]) ** 2 <= 1
        keep = np.isfinite(t) & (t > 0) & outer
        if self.inner is not None:
            keep &= (local[:, 0] / self.inner[0]) ** 2 + (local[:, 1] / self.inner[1]) ** 2 >= 1
        return np.where(keep, t, np.inf), np.broadcast_to(normal, rays.shape)


@dataclass
class Sphere:
    centre: tuple
    radius: float
    colour: tuple = BODY_RGB
    skin: bool = False        # realistic frames: the colour is a skin tone with a faint texture

    def albedo(self, points, contrast=0.0):
        if self.skin:
            return skin_albedo(points, self.colour, contrast)
        return np.broadcast_to(np.asarray(self.colour, np.float64), (len(points), 3))

    def intersect(self, rays):
        centre = np.asarray(self.centre, dtype=np.float64)
        a = np.einsum('ij,ij->i', rays, rays)
        b = -2 * rays @ centre
        c = centre @ centre - self.radius ** 2
        disc = b * b - 4 * a * c
        t = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
        t = np.where(t > 0, t, np.inf)
        return t, np.where(np.isfinite(t)[:, None], t[:, None] * rays - centre, rays)


@dataclass
class SyntheticFrame:
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    labels: np.ndarray = field(repr=False)   # index of the object seen per pixel, -1 for none


def camera_intrinsics(width, height, fov_deg=60.0):
    focal = width / (2 * np.tan(np.radians(fov_deg) / 2))
    return Intrinsics(focal, focal, (width - 1) / 2, (height - 1) / 2, width, height)


def render(objects, width=320, height=240, fov_deg=60.0, depth_noise_std=0.0, dropout=0.0, seed=0, level=None):
    """Ray-cast ``objects`` (Band, FlatRing, Sphere) -> SyntheticFrame. Depth noise is Gaussian
    (metres); ``dropout`` is the fraction of pixels whose depth is lost (0, like a sensor's holes).
    With ``level`` (a name in sensor.LEVELS) the frame has that level's camera artefacts instead (see the
    module docstring); ``depth_noise_std`` and ``dropout`` are then not used."""
    if level is not None:
        return _render_through_sensor(objects, width, height, fov_deg, artefact_level(level), seed)
    intrinsics = camera_intrinsics(width, height, fov_deg)
    v, u = np.mgrid[0:height, 0:width]
    rays = np.stack([(u.ravel() - intrinsics.cx) / intrinsics.fx, (v.ravel() - intrinsics.cy) / intrinsics.fy,
                     np.ones(u.size)], axis=1)   # z = 1, so the ray parameter t is the depth
    depth = np.full(u.size, np.inf)
    labels = np.full(u.size, -1)
    rgb = np.zeros((u.size, 3))
    unit_rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    for index, obj in enumerate(objects):
        t, normals = obj.intersect(rays)
        nearer = t < depth
        depth[nearer] = t[nearer]
        labels[nearer] = index
        lengths = np.maximum(np.linalg.norm(normals[nearer], axis=1), 1e-12)
        facing = np.abs(np.einsum('ij,ij->i', normals[nearer], unit_rays[nearer])) / lengths
        rgb[nearer] = np.asarray(obj.colour) * (0.45 + 0.55 * facing)[:, None]
    rng = np.random.default_rng(seed)
    seen = np.isfinite(depth)
    depth[~seen] = 0.0
    if depth_noise_std > 0:
        depth[seen] += rng.normal(0.0, depth_noise_std, seen.sum())
    if dropout > 0:
        depth[rng.random(u.size) < dropout] = 0.0
    return SyntheticFrame(rgb.reshape(height, width, 3).round().astype(np.uint8),
                          depth.reshape(height, width).astype(np.float32), intrinsics,
                          labels.reshape(height, width))


def _render_through_sensor(objects, width, height, fov_deg, level, seed):
    """Supersampled ray casting with looks, shading and a background, then ``sensor.capture``."""
    intrinsics = camera_intrinsics(width, height, fov_deg)
    k = level.supersample
    offsets = subpixel_offsets(k)
    v, u = np.mgrid[0:height, 0:width]
    u_hi = (np.repeat(np.repeat(u, k, axis=0), k, axis=1) + np.tile(offsets, (height * k, width))).ravel()
    v_hi = (np.repeat(np.repeat(v, k, axis=0), k, axis=1) + np.tile(offsets[:, None], (height, width * k))).ravel()
    rays = np.stack([(u_hi - intrinsics.cx) / intrinsics.fx, (v_hi - intrinsics.cy) / intrinsics.fy,
                     np.ones(u_hi.size)], axis=1)
    unit_rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    depth = np.full(u_hi.size, np.inf)
    labels = np.full(u_hi.size, -1)
    colour = np.zeros((u_hi.size, 3))
    for index, obj in enumerate(objects):
        candidates = _rays_near(rays, unit_rays, obj)     # only the rays that pass near the object
        t, normals = obj.intersect(rays[candidates])
        nearer = t < depth[candidates]
        hit = candidates[nearer]
        depth[hit] = t[nearer]
        labels[hit] = index
        lengths = np.maximum(np.linalg.norm(normals[nearer], axis=1), 1e-12)
        facing = np.abs(np.einsum('ij,ij->i', normals[nearer], unit_rays[hit])) / lengths
        albedo = obj.albedo(t[nearer, None] * rays[hit], level.texture_contrast)
        colour[hit] = albedo * (0.45 + 0.55 * facing)[:, None]
    if level.background_m > 0:
        behind = background_depth(rays, level.background_m)
        empty = ~np.isfinite(depth) & np.isfinite(behind)
        depth[empty] = behind[empty]
        colour[empty] = 0.8 * background_albedo(behind[empty, None] * rays[empty], level.texture_contrast)
    images = capture(colour.reshape(height * k, width * k, 3), depth.reshape(height * k, width * k),
                     labels.reshape(height * k, width * k), level, np.random.default_rng(seed))
    return SyntheticFrame(images.rgb, images.depth, intrinsics, images.labels)


def _rays_near(rays, unit_rays, obj):
    """Indices of the rays passing within the object's bounding sphere (all rays for unknown shapes)."""
    if isinstance(obj, Band):
        centre, radius = obj.centre, max(obj.semi_axes) + obj.height
    elif isinstance(obj, FlatRing):
        centre, radius = obj.centre, max(obj.outer)
    elif isinstance(obj, Sphere):
        centre, radius = obj.centre, obj.radius
    else:
        return np.arange(len(rays))
    centre = np.asarray(centre, np.float64)
    along = unit_rays @ centre
    off_axis = centre @ centre - along ** 2
    return np.flatnonzero((off_axis <= radius ** 2 * 1.0001) & (along > -radius))
