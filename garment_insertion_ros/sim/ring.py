"""The garment opening: a short cloth tube (ring) generated in code and its ordered point cloud.

Vertex layout: ``rows`` circles of ``columns`` vertices each, vertex index = row * columns + column,
row 0 at the top. PyBullet keeps the .obj vertex order as the simulation node order, so the ordered
opening point cloud (one point per angular column, the mean over the rows) has a fixed correspondence
over time for free.
"""
import dataclasses
import os

import numpy as np


@dataclasses.dataclass
class RingParams:
    """Cloth parameters in normalised units (radius 1 = the real opening radius)."""
    radius: float = 1.0
    height: float = 0.2            # band width of the tube ("small thickness" in the paper)
    columns: int = 32              # vertices around; = N_o, the opening point count
    rows: int = 4                  # vertex circles across the band
    mass: float = 0.5              # total mass
    stretch_stiffness: float = 500.0
    bending_stiffness: float = 50.0
    damping: float = 0.1
    friction: float = 0.5
    collision_margin: float = 0.02

    @property
    def nodes(self):
        return self.columns * self.rows

    @property
    def node_mass(self):
        return self.mass / self.nodes

    @classmethod
    def from_dict(cls, values):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f'unknown ring parameters: {sorted(unknown)}')
        return cls(**values)


def ring_vertices(params):
    """(rows * columns, 3) rest positions: a vertical tube centred on the origin, axis z."""
    angles = 2.0 * np.pi * np.arange(params.columns) / params.columns
    heights = np.linspace(params.height / 2, -params.height / 2, params.rows)
    circle = np.stack([params.radius * np.cos(angles), params.radius * np.sin(angles)], axis=1)
    rows = [np.column_stack([circle, np.full(params.columns, z)]) for z in heights]
    return np.concatenate(rows, axis=0)


def ring_triangles(params):
    """(2 * (rows - 1) * columns, 3) vertex indices, consistently wound (normals pointing out)."""
    cols = params.columns
    triangles = []
    for row in range(params.rows - 1):
        for col in range(cols):
            a = row * cols + col
            b = row * cols + (col + 1) % cols
            c = (row + 1) * cols + col
            d = (row + 1) * cols + (col + 1) % cols
            triangles.append((a, c, b))
            triangles.append((b, c, d))
    return np.asarray(triangles, dtype=np.int64)


def ring_edges(params):
    """Unique undirected mesh edges (E, 2): the ones whose stretch reveals a blow-up."""
    tris = ring_triangles(params)
    pairs = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=0)
    pairs = np.sort(pairs, axis=1)
    return np.unique(pairs, axis=0)


def write_ring_obj(params, directory):
    """Write the ring as a Wavefront .obj in ``directory`` and return its path."""
    path = os.path.join(directory, f'ring_{params.columns}x{params.rows}.obj')
    vertices = ring_vertices(params)
    lines = [f'v {x:.6f} {y:.6f} {z:.6f}' for x, y, z in vertices]
    lines += [f'f {a + 1} {b + 1} {c + 1}' for a, b, c in ring_triangles(params)]
    with open(path, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    return path


def column_vertices(params, column):
    """All vertex indices of one angular column (what a gripper pinching the band holds)."""
    return [row * params.columns + column for row in range(params.rows)]


def opening_points(node_positions, params):
    """Ordered opening point cloud (columns, 3): per angular column, the mean over the rows."""
    grid = np.asarray(node_positions).reshape(params.rows, params.columns, 3)
    return grid.mean(axis=0)


def opposite_column(params, column):
    return (column + params.columns // 2) % params.columns
