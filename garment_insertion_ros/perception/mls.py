"""Vectorised Moving Least Squares smoothing (Open3D has none).

For every point, all neighbours within ``radius`` (Open3D's fixed-radius search, exact like PCL's
radius search) define a local frame by PCA of their (unweighted) covariance, as PCL's
``MovingLeastSquares`` does. Then:

* ``manifold='surface'`` (PCL's behaviour): the point is projected onto the local plane; with
  ``order=2`` a height field w(a, b) = c0 + c1 a + c2 b + c3 a^2 + c4 ab + c5 b^2 over the plane is fitted
  by least squares with Gaussian weights exp(-d^2 / radius^2) (PCL's recommended ``sqr_gauss_param``),
  and the point is moved to the fitted surface above its plane projection (PCL's SIMPLE projection).
* ``manifold='curve'``: for 1-D structures such as the opening's contour, where the local plane is not
  defined; the local line (largest principal axis) replaces the plane and the two perpendicular offsets
  are fitted as polynomials of the arc parameter a.

``order=1`` uses the PCA plane / line only. Neighbourhoods too small for the polynomial fall back to the
plane / line, and points with fewer than 3 neighbours are left where they are.

Vectorisation: neighbourhoods are padded to the largest one and kept as separate (N, K) arrays per
coordinate and per monomial (numpy reduces those fast; (N, K, 3) blocks with a tiny last axis and
batched 3x3 / 6x6 matmuls are several times slower). No per-point Python loop.
"""
import numpy as np
import open3d as o3d

MANIFOLDS = ('surface', 'curve')


def radius_neighbourhoods(points, radius):
    """All neighbours within ``radius`` (self included) -> padded indices (N,K) and validity (N,K)."""
    tensor = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float64))
    search = o3d.core.nns.NearestNeighborSearch(tensor)
    search.fixed_radius_index(radius)
    flat, _, splits = search.fixed_radius_search(tensor, radius, sort=False)
    flat, splits = flat.numpy(), splits.numpy()
    counts = np.diff(splits)
    owner = np.repeat(np.arange(len(points)), counts)
    slot = np.arange(len(flat)) - splits[owner]
    indices = np.zeros((len(points), int(counts.max())), dtype=np.int64)
    valid = np.zeros(indices.shape, dtype=bool)
    indices[owner, slot] = flat
    valid[owner, slot] = True
    return indices, valid


def _monomials(a, b, order):
    """Polynomial terms of the local fit as a list of (N,K) arrays: in (a, b) for a surface, in a for a
    curve (b is None)."""
    if b is None:
        return [np.ones_like(a), a] + ([a * a] if order == 2 else [])
    return [np.ones_like(a), a, b] + ([a * a, a * b, b * b] if order == 2 else [])


def _constant_terms(terms, values, weights):
    """Weighted least squares of each (N,K) ``values`` array on ``terms`` -> the fitted constant term
    (the fit at the origin) per point and value, (N, len(values))."""
    count = len(terms)
    weighted = [weights * term for term in terms]
    normal = np.empty((len(weights), count, count))
    for p in range(count):
        for q in range(p, count):
            normal[:, p, q] = normal[:, q, p] = (weighted[p] * terms[q]).sum(axis=1)
    rhs = np.stack([np.stack([(w * value).sum(axis=1) for w in weighted], axis=1) for value in values], axis=2)
    # A tiny ridge keeps near-degenerate neighbourhoods solvable without biasing good ones.
    ridge = 1e-9 * np.trace(normal, axis1=1, axis2=2)[:, None, None] + 1e-15
    return np.linalg.solve(normal + ridge * np.eye(count), rhs)[:, 0, :]


def mls_smooth(points, radius, order=2, manifold='surface'):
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

    indices, valid = radius_neighbourhoods(points, radius)
    mask = valid.astype(np.float64)
    count = mask.sum(axis=1)
    coords = [points[:, axis][indices] for axis in range(3)]           # x, y, z as (N,K)
    centroid = np.stack([(c * mask).sum(axis=1) for c in coords], axis=1) / count[:, None]
    centred = [(c - centroid[:, axis, None]) * mask for axis, c in enumerate(coords)]
    covariance = np.empty((len(points), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            covariance[:, i, j] = covariance[:, j, i] = (centred[i] * centred[j]).sum(axis=1) / count
    _, axes = np.linalg.eigh(covariance)                                # columns by ascending variance
    smallest, middle, largest = axes[:, :, 0], axes[:, :, 1], axes[:, :, 2]

    def along(local, axis):                                             # (N,K) coordinate along (N,3) axes
        return sum(local[i] * axis[:, i, None] for i in range(3))

    if manifold == 'surface':
        origin = points - ((points - centroid) * smallest).sum(axis=1)[:, None] * smallest   # on the plane
        offset_axes = [smallest]
        needed = 6 if order == 2 else 3
    else:
        origin = centroid + ((points - centroid) * largest).sum(axis=1)[:, None] * largest   # on the line
        offset_axes = [middle, smallest]
        needed = 3 if order == 2 else 2

    smoothed = origin.copy()
    if order == 2:
        fit = count >= needed
        local = [coords[axis][fit] - origin[fit, axis, None] for axis in range(3)]
        weights = mask[fit] * np.exp(-(local[0] ** 2 + local[1] ** 2 + local[2] ** 2) / radius ** 2)
        a = along(local, largest[fit])
        b = along(local, middle[fit]) if manifold == 'surface' else None
        constants = _constant_terms(_monomials(a, b, order), [along(local, axis[fit]) for axis in offset_axes],
                                    weights)
        # The fitted surface / curve at the origin (a = b = 0) is the constant term.
        smoothed[fit] += sum(constants[:, k, None] * axis[fit] for k, axis in enumerate(offset_axes))
    too_few = count < 3
    smoothed[too_few] = points[too_few]
    return smoothed
