"""Turning an unordered opening cloud into N_o points ordered around the opening, the same way frame
after frame.

1. Order by angle around the centroid in the best-fit plane (the plane normal is oriented towards the
   camera at the origin, the angle measured from the camera x axis projected into the plane), which is
   right for any opening that is star-shaped around its centroid.
2. Resample the closed polyline to N_o points equally spaced in arc length.
3. With a previous frame: start the resampling at the point of the new curve nearest to the previous
   point 0 (so the start does not jitter by a sample spacing), try both directions, and keep the one
   that, after the best cyclic shift, has the smallest summed distance to the previous points.
4. With anchors (the grasped points and their known indices): those indices are pinned to the curve
   points nearest the grippers and the points between them spread evenly, so tangential drift along
   the opening cannot build up between frames.
"""
import numpy as np

from .geometry import fit_plane


def angles_in_plane(points):
    """Angle of each (M,3) point around the centroid in the best-fit plane (see the module docstring)."""
    centroid, normal, _ = fit_plane(points)
    if np.dot(normal, centroid) > 0:  # normal towards the camera, so the angle sense is stable
        normal = -normal
    reference = np.array([1.0, 0.0, 0.0])
    if abs(np.dot(reference, normal)) > 0.9:
        reference = np.array([0.0, 1.0, 0.0])
    u_axis = reference - np.dot(reference, normal) * normal
    u_axis /= np.linalg.norm(u_axis)
    v_axis = np.cross(normal, u_axis)
    offsets = points - centroid
    return np.arctan2(offsets @ v_axis, offsets @ u_axis)


def order_by_angle(points):
    """(M,3) -> the same points sorted by angle around their centroid in their best-fit plane."""
    angles = angles_in_plane(points)
    ordered = points[np.argsort(angles, kind='stable')]
    # Start at the point nearest to angle 0 so that the first frame has a deterministic start.
    start = int(np.argmin(np.abs(np.sort(angles))))
    return np.roll(ordered, -start, axis=0)


def angular_bin_medians(points, bins):
    """Coordinate-wise median point per angular sector (empty sectors skipped), in angle order: the
    centre line of a band of points, robust to a few stray points in a sector (unlike the mean)."""
    sector = np.floor((angles_in_plane(points) + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    order = np.argsort(sector, kind='stable')
    sector, points = sector[order], points[order]
    starts = np.flatnonzero(np.r_[True, sector[1:] != sector[:-1]])
    return np.array([np.median(part, axis=0) for part in np.split(points, starts[1:])])


def _closed_arc_lengths(polyline):
    segments = np.linalg.norm(np.roll(polyline, -1, axis=0) - polyline, axis=1)
    return np.concatenate([[0.0], np.cumsum(segments)])


def resample_closed(polyline, count, start=0.0):
    """Resample a closed (M,3) polyline to ``count`` points equally spaced in arc length, the first
    one at arc length ``start`` from polyline[0]."""
    arc = _closed_arc_lengths(polyline)
    length = arc[-1]
    closed = np.vstack([polyline, polyline[:1]])
    targets = (start + np.arange(count) * length / count) % length
    return np.stack([np.interp(targets, arc, closed[:, axis]) for axis in range(3)], axis=1)


def nearest_arc_length(polyline, point):
    """Arc length along a closed polyline of the point on it nearest to ``point``."""
    following = np.roll(polyline, -1, axis=0)
    direction = following - polyline
    length_sq = np.maximum(np.einsum('ij,ij->i', direction, direction), 1e-18)
    fraction = np.clip(np.einsum('ij,ij->i', point - polyline, direction) / length_sq, 0.0, 1.0)
    closest = polyline + fraction[:, None] * direction
    segment = int(np.argmin(np.linalg.norm(closest - point, axis=1)))
    arc = _closed_arc_lengths(polyline)
    return arc[segment] + fraction[segment] * np.sqrt(length_sq[segment])


def best_cyclic_alignment(points, previous):
    """Reorder (N,3) ``points`` by the cyclic shift and direction that minimise the summed distance to
    ``previous`` (N,3); returns (aligned points, summed distance)."""
    count = len(points)
    shifts = (np.arange(count)[:, None] + np.arange(count)[None, :]) % count   # (shift, index)
    best = None
    for candidate in (points, points[::-1]):
        costs = np.linalg.norm(candidate[shifts] - previous[None], axis=2).sum(axis=1)
        shift = int(np.argmin(costs))
        if best is None or costs[shift] < best[1]:
            best = (candidate[shifts[shift]], float(costs[shift]))
    return best


def resample_between_anchors(polyline, count, anchor_indices, anchor_positions):
    """Resample a closed polyline so that output index ``anchor_indices[k]`` lies at the curve point
    nearest to ``anchor_positions[k]`` (e.g. the points the grippers hold), the indices between two
    anchors equally spaced in arc length between them. Indices run along the polyline's direction."""
    arc = _closed_arc_lengths(polyline)
    length = arc[-1]
    anchors = sorted(zip((int(i) % count for i in anchor_indices),
                         (nearest_arc_length(polyline, np.asarray(p, float)) for p in anchor_positions)))
    targets = np.empty(count)
    for (index, start), (next_index, end) in zip(anchors, anchors[1:] + anchors[:1]):
        steps = (next_index - index) % count or count   # a single anchor spans the whole loop
        span = (end - start) % length or length
        targets[(index + np.arange(steps)) % count] = start + span * np.arange(steps) / steps
    closed = np.vstack([polyline, polyline[:1]])
    targets %= length
    return np.stack([np.interp(targets, arc, closed[:, axis]) for axis in range(3)], axis=1)


def nearest_indices(opening, grippers):
    """Indices of the (N,3) opening points nearest each gripper (G,3), or None when two grippers share
    one: the anchors of the ordering, chosen on a first frame."""
    indices = np.linalg.norm(np.asarray(opening)[None] - np.asarray(grippers)[:, None], axis=2).argmin(axis=1)
    return indices.astype(int) if len(set(indices.tolist())) == len(indices) else None


def ordered_opening(points, count, previous=None, anchors=None, in_order=False):
    """Unordered (M,3) opening cloud -> (count,3) ordered points, consistent with ``previous``.

    ``anchors`` = (indices (A,), positions (A,3)) pins those indices to the curve points nearest the
    positions (the grasped points, whose indices the controller knows); the direction is still the one
    closest to ``previous`` (or the default angle order on a first frame). ``in_order``: the points are
    already in order along the opening (an image contour's), which holds for any shape; else they are put
    in angle order (step 1 of the module docstring)."""
    polyline = np.asarray(points, np.float64) if in_order else order_by_angle(points)
    if anchors is not None:
        indices, positions = anchors
        reference = previous if previous is not None and len(previous) == count else resample_closed(polyline, count)
        candidates = [resample_between_anchors(direction, count, indices, positions)
                      for direction in (polyline, polyline[::-1].copy())]
        costs = [np.linalg.norm(candidate - reference, axis=1).sum() for candidate in candidates]
        return candidates[int(np.argmin(costs))]
    if previous is None or len(previous) != count:
        return resample_closed(polyline, count)
    best = None
    for direction in (polyline, polyline[::-1].copy()):
        start = nearest_arc_length(direction, previous[0])
        candidate = best_cyclic_alignment(resample_closed(direction, count, start), previous)
        if best is None or candidate[1] < best[1]:
            best = candidate
    return best[0]
