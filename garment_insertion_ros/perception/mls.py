"""Vectorised Moving Least Squares smoothing (Open3D has none).

For every point, the neighbours within ``radius`` (Open3D's hybrid KD-tree search, at most
``max_neighbors`` nearest; with a cap above the densest neighbourhood this is PCL's radius search) define a local frame by PCA of their (unweighted) covariance, as PCL's
``MovingLeastSquares`` does. Then:

* ``manifold='surface'`` (PCL's behaviour): the point is projected onto the local plane; with
  ``order=2`` a height field w(a, b) = c0 + c1 a + c2 b + c3 a^2 + c4 ab + c5 b^2 over the plane is fitted
  by least squares with Gaussian weights exp(-d^2 / radius^2) (PCL's default ``sqr_gauss_param``), and the
  point is moved to the fitted surface above its plane projection (PCL's SIMPLE projection).
* ``manifold='curve'``: for 1-D structures such as the opening's contour, where the local plane is not
  defined; the local line (largest principal axis) replaces the plane and the two perpendicular offsets
  are fitted as polynomials of the arc parameter a.

``order=1`` uses the PCA plane / line only. Neighbourhoods too small for the polynomial fall back to the
plane / line, and points with fewer than 3 neighbours are left where they are. All points are processed
at once as (N, K) neighbour blocks; there is no per-point Python loop.
"""
import numpy as np
import open3d as o3d

MANIFOLDS = ('surface', 'curve')


def radius_neighbors(points, radius, max_neighbors):
    """(N,3) -> neighbour indices (N,K) (self included, -1 padded) and a validity mask (N,K)."""
    tensor = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float64))
    search = o3d.core.nns.NearestNeighborSearch(tensor)
    search.hybrid_index(radius)
    indices, _, counts = search.hybrid_search(tensor, radius, max_neighbors)
    # Neighbours come nearest first, -1 padded; drop the columns no point needs.
    indices = indices.numpy()[:, :max(1, int(counts.numpy().max()))].astype(np.int64)
    return np.where(indices >= 0, indices, 0), indices >= 0


def _weighted_solve(design, values, weights):
    """Batched weighted least squares: design (N,K,P), values (N,K,C), weights (N,K) -> (N,P,C)."""
    weighted_t = (design * weights[..., None]).transpose(0, 2, 1)
    normal = weighted_t @ design
    rhs = weighted_t @ values
    # A tiny ridge keeps near-degenerate neighbourhoods solvable without visibly biasing good ones.
    ridge = 1e-9 * np.trace(normal, axis1=1, axis2=2)[:, None, None] + 1e-15
    return np.linalg.solve(normal + ridge * np.eye(design.shape[2]), rhs)


def _dot(a, b):
    """Row-wise dot products of (N,3) arrays."""
    return (a * b).sum(axis=1)


def _project(local, axis):
    """(N,K,3) neighbour offsets onto one (N,3) axis per point -> (N,K)."""
    return (local @ axis[:, :, None])[:, :, 0]


def _monomials_2d(a, b, order):
    terms = [np.ones_like(a), a, b]
    if order >= 2:
        terms += [a * a, a * b, b * b]
    return np.stack(terms, axis=-1)


def _monomials_1d(a, order):
    return np.stack([a ** power for power in range(order + 1)], axis=-1)


def mls_smooth(points, radius, order=2, manifold='surface', max_neighbors=32):
    """Return the (N,3) smoothed copy of ``points``; see the module docstring for the method."""
    if manifold not in MANIFOLDS:
        raise ValueError(f'manifold must be one of {MANIFOLDS}, got {manifold!r}')
    if order not in (1, 2):
        raise ValueError(f'order must be 1 or 2, got {order}')
    if radius <= 0:
        raise ValueError(f'radius must be > 0, got {radius}')
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 3:
        return points.copy()

    indices, valid = radius_neighbors(points, radius, max_neighbors)
    neighbors = points[indices]                          # (N,K,3)
    mask = valid.astype(np.float64)
    count = mask.sum(axis=1)
    centroid = (neighbors * mask[..., None]).sum(axis=1) / count[:, None]
    centred = (neighbors - centroid[:, None]) * mask[..., None]
    covariance = centred.transpose(0, 2, 1) @ centred / count[:, None, None]
    _, axes = np.linalg.eigh(covariance)                 # columns sorted by ascending variance
    smallest, middle, largest = axes[:, :, 0], axes[:, :, 1], axes[:, :, 2]

    if manifold == 'surface':
        along_normal = _dot(points - centroid, smallest)
        origin = points - along_normal[:, None] * smallest   # query projected onto the PCA plane
        offset_axes = smallest[:, None, :]                    # (N,1,3): one fitted offset
        needed = 6 if order == 2 else 3
    else:
        along_line = _dot(points - centroid, largest)
        origin = centroid + along_line[:, None] * largest     # query projected onto the PCA line
        offset_axes = np.stack([middle, smallest], axis=1)    # (N,2,3): two fitted offsets
        needed = 3 if order == 2 else 2

    smoothed = origin.copy()
    if order == 2:
        local = neighbors - origin[:, None]
        weights = mask * np.exp(-(local * local).sum(axis=2) / radius ** 2)
        if manifold == 'surface':
            design = _monomials_2d(_project(local, largest), _project(local, middle), order)
        else:
            design = _monomials_1d(_project(local, largest), order)
        offsets = local @ offset_axes.transpose(0, 2, 1)     # (N,K,C) coordinates along the offset axes
        fit = count >= needed
        if fit.any():
            coefficients = _weighted_solve(design[fit], offsets[fit], weights[fit])
            # The fitted surface/curve at the origin (a = b = 0) is the constant term.
            smoothed[fit] += (coefficients[:, 0:1, :] @ offset_axes[fit])[:, 0, :]
    too_few = count < 3
    smoothed[too_few] = points[too_few]
    return smoothed
