"""The body-axis frame of a task: depth along the insertion axis and 2D coordinates in the plane
perpendicular to it (the plane every projection of the costs lives in)."""
from dataclasses import dataclass

import numpy as np


def _perpendicular_basis(direction):
    """Two unit vectors u, v with (u, v, direction) right-handed and orthonormal."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u)
    v = np.cross(direction, u)
    return u, v


@dataclass(frozen=True)
class AxisFrame:
    origin: np.ndarray      # (3,) a point on the body axis (depth 0)
    direction: np.ndarray   # (3,) unit vector, direction of insertion (depth grows along it)
    u: np.ndarray           # (3,) first in-plane axis
    v: np.ndarray           # (3,) second in-plane axis

    @classmethod
    def from_axis(cls, origin, direction):
        origin = np.asarray(origin, dtype=np.float64).reshape(3)
        direction = np.asarray(direction, dtype=np.float64).reshape(3)
        norm = np.linalg.norm(direction)
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError(f'axis_direction must be a non-zero finite vector, got {direction}')
        direction = direction / norm
        u, v = _perpendicular_basis(direction)
        return cls(origin, direction, u, v)

    def depth(self, points):
        """Signed distance along the axis from the origin, shape points.shape[:-1]."""
        return (np.asarray(points) - self.origin) @ self.direction

    def project(self, points):
        """2D coordinates in the plane perpendicular to the axis, shape points.shape[:-1] + (2,)."""
        rel = np.asarray(points) - self.origin
        return np.stack([rel @ self.u, rel @ self.v], axis=-1)

    def lift(self, planar, depth=0.0):
        """Inverse of (project, depth): 3D points from 2D plane coordinates and a depth."""
        planar = np.asarray(planar, dtype=np.float64)
        return (self.origin + planar[..., :1] * self.u + planar[..., 1:2] * self.v
                + np.asarray(depth, dtype=np.float64)[..., None] * self.direction)

    def planar_vector(self, planar):
        """3D displacement for a 2D in-plane displacement (no depth component)."""
        planar = np.asarray(planar, dtype=np.float64)
        return planar[..., :1] * self.u + planar[..., 1:2] * self.v
