"""Rigid primitive shapes: surface triangulation (for point sampling and rendering meshes),
inside tests (to drop the hidden surfaces where parts of a compound body overlap) and PyBullet shapes.

Sizes are in normalised units. Cylinders and capsules run along their local z axis; ``length`` is the
straight part (for a capsule the caps are added on top).
"""
import dataclasses

import numpy as np

from garment_insertion_ros.sim import geometry

KINDS = ('box', 'sphere', 'cylinder', 'capsule', 'ellipsoid')


@dataclasses.dataclass
class Primitive:
    kind: str
    size: tuple                   # box: half extents (3); sphere: (r,); cylinder/capsule: (r, length); ellipsoid: radii (3)
    position: tuple = (0.0, 0.0, 0.0)
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'unknown primitive kind {self.kind!r}; known: {KINDS}')
        self.size = tuple(float(s) for s in np.atleast_1d(self.size))
        self.position = tuple(float(v) for v in self.position)
        self.orientation = tuple(float(v) for v in self.orientation)

    def to_dict(self):
        return dataclasses.asdict(self)


def _uv_sphere(radii, segments=24, rings=12):
    """Triangulated ellipsoid with poles on z."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    vertices = [(0, 0, radii[2])]
    for t in theta[1:-1]:
        for f in phi:
            vertices.append((radii[0] * np.sin(t) * np.cos(f), radii[1] * np.sin(t) * np.sin(f), radii[2] * np.cos(t)))
    vertices.append((0, 0, -radii[2]))
    tris = []
    for j in range(segments):
        tris.append((0, 1 + j, 1 + (j + 1) % segments))
    for i in range(rings - 2):
        for j in range(segments):
            a = 1 + i * segments + j
            b = 1 + i * segments + (j + 1) % segments
            c = a + segments
            d = b + segments
            tris += [(a, c, b), (b, c, d)]
    bottom = len(vertices) - 1
    base = 1 + (rings - 2) * segments
    for j in range(segments):
        tris.append((base + j, bottom, base + (j + 1) % segments))
    return np.asarray(vertices, float), np.asarray(tris, np.int64)


def _cylinder(radius, length, segments=32, caps=True):
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
    top = np.column_stack([ring, np.full(segments, length / 2)])
    bottom = np.column_stack([ring, np.full(segments, -length / 2)])
    vertices = np.concatenate([top, bottom, [(0, 0, length / 2), (0, 0, -length / 2)]])
    tris = []
    for j in range(segments):
        k = (j + 1) % segments
        tris += [(j, segments + j, k), (k, segments + j, segments + k)]
        if caps:
            tris += [(2 * segments, j, k), (2 * segments + 1, segments + k, segments + j)]
    return vertices, np.asarray(tris, np.int64)


def _box(half):
    hx, hy, hz = half
    vertices = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    tris = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
            (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return vertices, np.asarray(tris, np.int64)


def _capsule(radius, length, segments=24, rings=12):
    vertices, tris = _uv_sphere((radius, radius, radius), segments, rings)
    vertices = vertices.copy()
    # Split the sphere at the equator and push the halves apart: a capsule surface.
    vertices[:, 2] += np.where(vertices[:, 2] >= 0, length / 2, -length / 2)
    side_v, side_t = _cylinder(radius, length, segments, caps=False)
    return np.concatenate([vertices, side_v[:2 * segments]]), np.concatenate([tris, side_t + len(vertices)])


def local_mesh(primitive):
    """Triangle mesh of the primitive in its own frame: (V, 3) vertices, (F, 3) triangles."""
    s = primitive.size
    if primitive.kind == 'box':
        return _box(s)
    if primitive.kind == 'sphere':
        return _uv_sphere((s[0], s[0], s[0]))
    if primitive.kind == 'ellipsoid':
        return _uv_sphere(s)
    if primitive.kind == 'cylinder':
        return _cylinder(s[0], s[1])
    return _capsule(s[0], s[1])


def world_mesh(primitive):
    vertices, tris = local_mesh(primitive)
    return geometry.transform_points(vertices, primitive.position, primitive.orientation), tris


def project_to_surface(primitive, points):
    """Move points sampled on the faceted mesh onto the exact curved surface (facets cut chords)."""
    local = geometry.inverse_transform_points(points, primitive.position, primitive.orientation)
    s = primitive.size
    if primitive.kind == 'sphere':
        local = s[0] * local / np.linalg.norm(local, axis=1, keepdims=True)
    elif primitive.kind == 'ellipsoid':
        scaled = local / np.asarray(s)
        local = np.asarray(s) * scaled / np.linalg.norm(scaled, axis=1, keepdims=True)
    elif primitive.kind == 'cylinder':
        side = np.abs(local[:, 2]) < s[1] / 2 - 1e-9          # cap points are already exact
        radial = np.linalg.norm(local[side, :2], axis=1, keepdims=True)
        local[side, :2] *= s[0] / radial
    elif primitive.kind == 'capsule':
        along = np.clip(local[:, 2], -s[1] / 2, s[1] / 2)
        axis_point = np.column_stack([np.zeros_like(along), np.zeros_like(along), along])
        offset = local - axis_point
        local = axis_point + s[0] * offset / np.linalg.norm(offset, axis=1, keepdims=True)
    else:
        return np.asarray(points)
    return geometry.transform_points(local, primitive.position, primitive.orientation)


def contains(primitive, points, tolerance=1e-3):
    """Boolean mask of points strictly inside the primitive (by more than ``tolerance``)."""
    local = geometry.inverse_transform_points(points, primitive.position, primitive.orientation)
    s = primitive.size
    if primitive.kind == 'box':
        return np.all(np.abs(local) < np.asarray(s) - tolerance, axis=1)
    if primitive.kind == 'sphere':
        return np.linalg.norm(local, axis=1) < s[0] - tolerance
    if primitive.kind == 'ellipsoid':
        shrunk = np.maximum(np.asarray(s) - tolerance, 1e-9)
        return np.sum((local / shrunk) ** 2, axis=1) < 1.0
    if primitive.kind == 'cylinder':
        radial = np.linalg.norm(local[:, :2], axis=1)
        return (radial < s[0] - tolerance) & (np.abs(local[:, 2]) < s[1] / 2 - tolerance)
    along = np.clip(local[:, 2], -s[1] / 2, s[1] / 2)
    nearest = np.column_stack([np.zeros_like(along), np.zeros_like(along), along])
    return np.linalg.norm(local - nearest, axis=1) < s[0] - tolerance


def collision_shape_arguments(primitive, hull_points=128):
    """Keyword arguments for one entry of p.createCollisionShapeArray / createVisualShapeArray.

    Ellipsoids become a convex hull of ``hull_points`` surface points (PyBullet has no ellipsoid; a small
    hull is several times cheaper in cloth contact than a dense one, see NOTES.md), handed over as an .obj
    file: PyBullet keeps every shape made from a vertex list for the life of the process.
    """
    import pybullet as p

    from garment_insertion_ros.sim.meshio import cached_obj
    s = primitive.size
    if primitive.kind == 'box':
        return dict(shapeType=p.GEOM_BOX, halfExtents=list(s))
    if primitive.kind == 'sphere':
        return dict(shapeType=p.GEOM_SPHERE, radius=s[0])
    if primitive.kind == 'cylinder':
        return dict(shapeType=p.GEOM_CYLINDER, radius=s[0], height=s[1])
    if primitive.kind == 'capsule':
        return dict(shapeType=p.GEOM_CAPSULE, radius=s[0], height=s[1])
    return dict(shapeType=p.GEOM_MESH, fileName=cached_obj(*hull_mesh(primitive, hull_points)))


def hull_mesh(primitive, hull_points=128):
    """(V, 3) vertices and (F, 3) triangles of an ellipsoid's collision hull (see collision_shape_arguments)."""
    segments = max(8, int(np.sqrt(hull_points * 2)))
    return _uv_sphere(primitive.size, segments=segments, rings=max(4, segments // 2))
