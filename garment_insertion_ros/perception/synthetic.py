"""Synthetic RGB-D frames with known ground truth, for tests and the benchmark (no simulator needed).

A numpy ray caster with a pinhole camera at the origin (optical frame: x right, y down, z forward)
renders analytic shapes into a z-buffer: an elliptical cloth band (a short tube like the sim's ring),
a flat ring or disc, and spheres (a head, the grippers). Depth is the z coordinate in metres; colour is
the object's colour shaded by the viewing angle so that value varies while hue stays put.
"""
from dataclasses import dataclass, field

import numpy as np

from .geometry import Intrinsics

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


def render(objects, width=320, height=240, fov_deg=60.0, depth_noise_std=0.0, dropout=0.0, seed=0):
    """Ray-cast ``objects`` (Band, FlatRing, Sphere) -> SyntheticFrame. Depth noise is Gaussian
    (metres); ``dropout`` is the fraction of pixels whose depth is lost (0, like a sensor's holes)."""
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
