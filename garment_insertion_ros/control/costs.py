"""MPC costs of the paper's Sec. VI, vectorised over B candidate predictions (no per-candidate loop).

All lengths are divided by the task's ``scale`` (real opening radius per normalised unit), so costs are in
normalised units (opening radius 1) whatever units the clouds come in, and one weight w fits all scenes.

- eq. 6  C_prog = mean_i |depth(p_i) - target_depth|: depth of each predicted opening point along the body
  axis (its projection on the axis) against the desired depth.
- eq. 7  C_cov = 1 - N_in / N_b: share of the body's cross-section samples (uniform density, see
  cross_section.py) outside the predicted opening projected on the same plane (nonzero winding).
- eq. 5  C = C_prog + w * C_cov.
- centroid baseline (Sec. VII-B): C = C_prog + w_c * |centroid(projected opening) - centroid(cross-section)|.

Tightness (not in the paper; an optional MPC term, ``margin_weight``): C_tight = mean over the
cross-section's outline samples of max(0, 1 - d / margin), d the in-plane distance from the sample to the
nearest edge of the projected opening. It is 0 when the opening keeps ``margin`` from the whole outline
and grows as the opening closes in on the body, where C_cov only tells inside from outside.

Predicted stretch (not in the paper; the garment-aware MPC's check, mpc.py): each ordered opening is two
halves of cloth between the grasped points. A half's stretch is its summed edge lengths against the same
edges on the rest circle; the larger of the two halves is the opening's stretch. Summing a half's edges
averages out the model's per-point error, which the largest single edge does not: on 446 executed MPC
moves the largest predicted edge read 0.09 more than the observed one (median), the halves 0.003.
"""
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.control.polygon import points_in_polygons


def _as_batch(openings):
    openings = np.asarray(openings, dtype=np.float64)
    if openings.ndim == 2:
        openings = openings[None]
    if openings.ndim != 3 or openings.shape[-1] != 3:
        raise ValueError(f'openings must be (B, N_o, 3) or (N_o, 3), got {openings.shape}')
    return openings


def progress_cost(openings, frame, target_depth, scale=1.0):
    """eq. 6 for every candidate: (B,) mean absolute depth error in normalised units."""
    depth = frame.depth(_as_batch(openings))
    return np.abs(depth - target_depth).mean(axis=-1) / scale


def coverage_fraction(openings, cross_section, inset=0.0):
    """(B,) share of the cross-section samples inside each projected opening polygon; with ``inset`` > 0 (in
    the clouds' units) only those at least that far inside, i.e. inside the polygon shrunk by ``inset``."""
    polygons = cross_section.frame.project(_as_batch(openings))
    samples = np.asarray(cross_section.samples, dtype=np.float64)
    inside = points_in_polygons(polygons, samples)
    if inset > 0:
        inside &= polygon_edge_distances(polygons, samples) >= inset
    return inside.mean(axis=-1)


def polygon_edge_distances(polygons, points):
    """(B, K) in-plane distance from each of the K points (K, 2) to the nearest edge of each closed polygon
    (B, N, 2)."""
    ax, ay = polygons[..., 0:1], polygons[..., 1:2]                                   # (B, N, 1) edge starts
    dx = np.roll(polygons[..., 0], -1, axis=1)[..., None] - ax
    dy = np.roll(polygons[..., 1], -1, axis=1)[..., None] - ay
    rx, ry = points[:, 0] - ax, points[:, 1] - ay                                     # (B, N, K)
    t = np.clip((rx * dx + ry * dy) / np.maximum(dx * dx + dy * dy, 1e-300), 0.0, 1.0)
    return np.sqrt(((rx - t * dx) ** 2 + (ry - t * dy) ** 2).min(axis=1))


def coverage_cost(openings, cross_section):
    """eq. 7 for every candidate: (B,) in [0, 1]."""
    return 1.0 - coverage_fraction(openings, cross_section)


def centroid_distance(openings, cross_section, scale=1.0):
    """(B,) distance between the projected opening's centroid and the cross-section's, normalised units."""
    planar = cross_section.frame.project(_as_batch(openings))
    return np.linalg.norm(planar.mean(axis=1) - cross_section.centroid, axis=-1) / scale


@dataclass(frozen=True)
class CostBreakdown:
    total: np.ndarray       # (B,)
    progress: np.ndarray    # (B,) C_prog
    shape: np.ndarray       # (B,) C_cov for the coverage cost, centroid distance for the centroid cost


def coverage_total_cost(openings, cross_section, target_depth, weight, scale=1.0):
    """eq. 5: C = C_prog + w * C_cov, (B,) each."""
    progress = progress_cost(openings, cross_section.frame, target_depth, scale)
    coverage = coverage_cost(openings, cross_section)
    return CostBreakdown(progress + weight * coverage, progress, coverage)


def centroid_total_cost(openings, cross_section, target_depth, weight, scale=1.0):
    """Centroid baseline: C = C_prog + w_c * centroid distance, (B,) each."""
    progress = progress_cost(openings, cross_section.frame, target_depth, scale)
    distance = centroid_distance(openings, cross_section, scale)
    return CostBreakdown(progress + weight * distance, progress, distance)


COST_FUNCTIONS = {'coverage': coverage_total_cost, 'centroid': centroid_total_cost}


def grasped_indices(opening, grippers):
    """(2,) indices of the opening points nearest to each gripper: where the two halves meet."""
    opening = np.asarray(opening, dtype=np.float64)
    distance = np.linalg.norm(opening[None] - np.asarray(grippers, dtype=np.float64)[:, None], axis=-1)
    return distance.argmin(axis=1)


def half_stretch(openings, grasped, rest_radius=1.0, scale=1.0):
    """(B,) relative stretch of the more stretched half of each ordered opening between the grasped points
    (the whole ring when both grippers hold the same point); rest_radius in normalised units."""
    openings = _as_batch(openings)
    n = openings.shape[1]
    edges = np.linalg.norm(np.roll(openings, -1, axis=1) - openings, axis=-1)     # edge k: point k -> k + 1
    rest_edge = 2.0 * rest_radius * scale * np.sin(np.pi / n)
    first, last = sorted(int(i) % n for i in grasped)
    total = edges.sum(axis=-1)
    if first == last:
        return total / (n * rest_edge) - 1.0
    one = edges[:, first:last].sum(axis=-1)
    return np.maximum(one / ((last - first) * rest_edge), (total - one) / ((n - last + first) * rest_edge)) - 1.0


def tightness_cost(openings, cross_section, margin, scale=1.0, outline_points=32, chunk=128):
    """(B,) C_tight (see above), margin in normalised units, over at most ``outline_points`` of the outline
    (evenly picked); chunked over candidates to bound memory."""
    planar = cross_section.frame.project(_as_batch(openings)) / scale
    outline = np.asarray(cross_section.outline, dtype=np.float64) / scale
    if len(outline) > outline_points:
        outline = outline[np.linspace(0, len(outline) - 1, outline_points).astype(int)]
    if len(outline) == 0:
        return np.zeros(len(planar))
    out = np.empty(len(planar))
    for begin in range(0, len(planar), chunk):
        gap = polygon_edge_distances(planar[begin:begin + chunk], outline)      # (b, K)
        out[begin:begin + chunk] = np.maximum(0.0, 1.0 - gap / margin).mean(axis=-1)
    return out
