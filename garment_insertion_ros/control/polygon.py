"""Vectorised point-in-polygon for many polygons at once (B polygons x M points).

Nonzero winding rule (Sunday's signed crossing number): a point is inside when the closed polygon winds
around it a non-zero number of times. This is correct for concave outlines, for self-touching ones (a
vertex or an edge met twice: coincident edges traversed in opposite directions cancel) and for
self-overlapping ones (a cloth loop folded over itself still encloses what is under both layers, which
an even-odd rule would call outside). Points exactly on an edge may fall either way.

Two code paths with identical results: when the query points lie on few distinct rows (the body's
cross-section samples lie on a grid) the edge/row intersections are computed once per row, which leaves
one comparison per (polygon, point, edge); otherwise a chunked full broadcast is used.
"""
import numpy as np

# Above this many distinct y values the per-row path stops paying off.
_MAX_ROWS_FOR_ROW_PATH = 96
# Elements per temporary array of the full-broadcast path (bounds memory to tens of MB).
_CHUNK_ELEMENTS = 2_000_000


def _edges(polygons):
    start = polygons
    end = np.roll(polygons, -1, axis=1)
    return start[..., 0], start[..., 1], end[..., 0], end[..., 1]


def _winding_on_row(x0, y0, x1, y1, row_y, row_x):
    """Winding numbers (B, M_row) of points (row_x, row_y) for edges given as (B, E) arrays."""
    upward = (y0 <= row_y) & (y1 > row_y)
    downward = (y1 <= row_y) & (y0 > row_y)
    sign = upward.astype(np.int16) - downward.astype(np.int16)            # (B, E)
    dy = np.where(sign != 0, y1 - y0, 1.0)
    x_cross = x0 + (row_y - y0) * (x1 - x0) / dy                        # (B, E)
    x_cross = np.where(sign != 0, x_cross, -np.inf)                       # never right of a point
    right_of_point = row_x[None, :, None] < x_cross[:, None, :]          # (B, M_row, E)
    return np.einsum('bme,be->bm', right_of_point.astype(np.int16), sign, dtype=np.int32)


def winding_numbers(polygons, points):
    """Winding number of every point with respect to every closed polygon.

    polygons: (B, N, 2) vertices in order (the closing edge N-1 -> 0 is implied).
    points: (M, 2). Returns (B, M) int32.
    """
    polygons = np.asarray(polygons, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    if polygons.ndim != 3 or polygons.shape[-1] != 2:
        raise ValueError(f'polygons must be (B, N, 2), got {polygons.shape}')
    if points.ndim != 2 or points.shape[-1] != 2:
        raise ValueError(f'points must be (M, 2), got {points.shape}')
    n_polygons, n_points = polygons.shape[0], points.shape[0]
    result = np.zeros((n_polygons, n_points), dtype=np.int32)
    if n_polygons == 0 or n_points == 0 or polygons.shape[1] < 3:
        return result
    x0, y0, x1, y1 = _edges(polygons)
    rows, row_of_point = np.unique(points[:, 1], return_inverse=True)
    if len(rows) <= _MAX_ROWS_FOR_ROW_PATH:
        for row_index, row_y in enumerate(rows):
            members = np.flatnonzero(row_of_point == row_index)
            result[:, members] = _winding_on_row(x0, y0, x1, y1, row_y, points[members, 0])
        return result
    n_edges = polygons.shape[1]
    chunk = max(1, _CHUNK_ELEMENTS // (n_polygons * n_edges))
    for begin in range(0, n_points, chunk):
        px = points[begin:begin + chunk, 0][None, :, None]
        py = points[begin:begin + chunk, 1][None, :, None]
        a_x, a_y, b_x, b_y = (c[:, None, :] for c in (x0, y0, x1, y1))
        # isLeft > 0: point left of the directed edge.
        is_left = (b_x - a_x) * (py - a_y) - (px - a_x) * (b_y - a_y)
        up = (a_y <= py) & (b_y > py) & (is_left > 0)
        down = (b_y <= py) & (a_y > py) & (is_left < 0)
        result[:, begin:begin + chunk] = up.sum(-1, dtype=np.int32) - down.sum(-1, dtype=np.int32)
    return result


def points_in_polygons(polygons, points):
    """(B, M) bool: point m inside polygon b (nonzero winding)."""
    return winding_numbers(polygons, points) != 0
