"""Vectorised point-in-polygon for many polygons at once (B polygons x M points).

Nonzero winding rule (Sunday's signed crossing number): a point is inside when the closed polygon winds
around it a non-zero number of times. This is correct for concave outlines, for self-touching ones (a
vertex or an edge met twice: coincident edges traversed in opposite directions cancel) and for
self-overlapping ones (a cloth loop folded over itself still encloses what is under both layers, which
an even-odd rule would call outside). Points exactly on an edge may fall either way.

Two code paths with identical results:
- lattice path, when the points take few distinct y (rows) and x (columns) values, as the body's
  cross-section samples do: each edge's crossing of each row is binned to the first column right of it,
  and a suffix sum over the columns gives the winding number of every lattice cell at once. Work is
  O(B * rows * edges + B * rows * columns), independent of the number of points;
- full path otherwise: a chunked broadcast over (polygon, point, edge).
"""
import numpy as np

# The lattice path is used while rows * columns stays below this multiple of the point count (+ slack).
_LATTICE_CELLS_PER_POINT = 8
_LATTICE_SLACK = 4096
# Elements per temporary array of the full-broadcast path (bounds memory to tens of MB).
_CHUNK_ELEMENTS = 2_000_000


def _edges(polygons):
    start = polygons
    end = np.roll(polygons, -1, axis=1)
    return start[..., 0], start[..., 1], end[..., 0], end[..., 1]


def _winding_on_lattice(x0, y0, x1, y1, rows, row_of_point, columns, column_of_point):
    n_polygons, n_rows, n_columns = x0.shape[0], len(rows), len(columns)
    # Per edge once: its y span (half-open [low, high), so a vertex on a row counts once), direction, slope.
    low, high = np.minimum(y0, y1), np.maximum(y0, y1)
    sign = np.where(y1 > y0, 1.0, -1.0)
    slope = (x1 - x0) / np.where(y1 != y0, y1 - y0, 1.0)
    row_y = rows[None, :, None]
    polygon, row, edge = np.nonzero((low[:, None, :] <= row_y) & (high[:, None, :] > row_y))   # (B, R, E)
    x_cross = x0[polygon, edge] + (rows[row] - y0[polygon, edge]) * slope[polygon, edge]
    # A crossing counts for the points strictly left of it: columns [0, first_right).
    first_right = np.searchsorted(columns, x_cross, side='left')
    histogram = np.bincount((polygon * n_rows + row) * (n_columns + 1) + first_right,
                            weights=sign[polygon, edge], minlength=n_polygons * n_rows * (n_columns + 1))
    histogram = histogram.reshape(n_polygons, n_rows, n_columns + 1)
    # winding at column c = sum of the crossings binned at c + 1 or later
    suffix = np.cumsum(histogram[..., :0:-1], axis=-1)[..., ::-1]
    winding = suffix.reshape(n_polygons, n_rows * n_columns)
    return np.rint(winding[:, row_of_point * n_columns + column_of_point]).astype(np.int32)


def _winding_full(x0, y0, x1, y1, points):
    n_polygons, n_edges = x0.shape
    result = np.zeros((n_polygons, len(points)), dtype=np.int32)
    chunk = max(1, _CHUNK_ELEMENTS // (n_polygons * n_edges))
    a_x, a_y, b_x, b_y = (c[:, None, :] for c in (x0, y0, x1, y1))
    for begin in range(0, len(points), chunk):
        px = points[begin:begin + chunk, 0][None, :, None]
        py = points[begin:begin + chunk, 1][None, :, None]
        # isLeft > 0: point left of the directed edge.
        is_left = (b_x - a_x) * (py - a_y) - (px - a_x) * (b_y - a_y)
        up = (a_y <= py) & (b_y > py) & (is_left > 0)
        down = (b_y <= py) & (a_y > py) & (is_left < 0)
        result[:, begin:begin + chunk] = up.sum(-1, dtype=np.int32) - down.sum(-1, dtype=np.int32)
    return result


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
    if polygons.shape[0] == 0 or len(points) == 0 or polygons.shape[1] < 3:
        return np.zeros((polygons.shape[0], len(points)), dtype=np.int32)
    x0, y0, x1, y1 = _edges(polygons)
    rows, row_of_point = np.unique(points[:, 1], return_inverse=True)
    columns, column_of_point = np.unique(points[:, 0], return_inverse=True)
    if len(rows) * len(columns) <= _LATTICE_CELLS_PER_POINT * len(points) + _LATTICE_SLACK:
        return _winding_on_lattice(x0, y0, x1, y1, rows, row_of_point.reshape(-1), columns,
                                   column_of_point.reshape(-1))
    return _winding_full(x0, y0, x1, y1, points)


def points_in_polygons(polygons, points):
    """(B, M) bool: point m inside polygon b (nonzero winding)."""
    return winding_numbers(polygons, points) != 0
