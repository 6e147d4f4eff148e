"""Continuity of the opening along the ring: a point far from its neighbours around the opening is an
outlier (a mixed depth pixel that survived, a speck of garment colour on the floor), never part of the
opening.

* ``remove_ring_outliers``: on the cloud, before smoothing, in the order along the ring: the contour's own
  order for points from an image contour, else angle order around their centroid. A point farther than
  ``max(outlier_min_m, outlier_ratio x the median such distance)`` from the coordinate-wise median of its
  ``outlier_window`` neighbours on either side is dropped (twice, so a cluster of outliers that shielded
  each other goes too). Dropping more than ``max_outlier_fraction`` of the points means the cloud is not
  one ring: the frame is refused.
* ``check_ring``: on the ordered N_o points, the last line of defence. A point farther than
  ``spike_spacing_ratio`` median spacings from the midpoint of its two neighbours is a spike; spikes are
  re-interpolated between their neighbours, worst first, unless more than two in a row (or a quarter of
  the points) need it: then the frame is refused.
Refused frames raise ``OpeningNotFound('discontinuous', ...)``: the node reports it and keeps its state.
"""
import numpy as np

from .errors import OpeningNotFound
from .ordering import order_by_angle

REPAIRABLE_RUN = 2   # longest run of consecutive spikes that is re-interpolated rather than refused


def remove_ring_outliers(points, config, ordered=False):
    """(M,3) opening cloud -> the same cloud without its outliers (see the module docstring); ``ordered``:
    the points are already in order along the ring (an image contour's), else they are put in angle order."""
    if config.outlier_window <= 0 or len(points) < 2 * config.outlier_window + 3:
        return points
    kept = np.asarray(points) if ordered else order_by_angle(points)
    for _ in range(2):
        far = _far_from_neighbours(kept, config.outlier_window, config.outlier_ratio, config.outlier_min_m)
        if not far.any():
            break
        kept = kept[~far]
    removed = 1.0 - len(kept) / len(points)
    if removed > config.max_outlier_fraction:
        raise OpeningNotFound('discontinuous', f'{100 * removed:.0f} % of the opening points lie far from their '
                                               f'neighbours around the ring (at most '
                                               f'{100 * config.max_outlier_fraction:.0f} % are dropped)')
    return kept


def _far_from_neighbours(ordered, half_window, ratio, minimum_m):
    count = len(ordered)
    offsets = np.concatenate([np.arange(-half_window, 0), np.arange(1, half_window + 1)])
    neighbours = ordered[(np.arange(count)[:, None] + offsets) % count]          # (M, 2w, 3)
    distance = np.linalg.norm(ordered - np.median(neighbours, axis=1), axis=1)
    return distance > max(minimum_m, ratio * float(np.median(distance)))


def check_ring(ordered, config):
    """(N_o,3) ordered opening -> the same with isolated spikes re-interpolated; OpeningNotFound
    ('discontinuous') when longer runs of spikes remain (see the module docstring). The worst spike is
    repaired first (its neighbours look off only because of it), then the next, while any is left."""
    repaired = np.asarray(ordered, np.float64).copy()
    count = len(repaired)
    fixed = np.zeros(count, bool)
    while True:
        deviation, spacing = _midpoint_deviation(repaired)
        worst = int(np.argmax(deviation))
        if deviation[worst] <= config.spike_spacing_ratio * spacing:
            return repaired
        fixed[worst] = True
        runs = _cyclic_runs(fixed)
        if max(length for _, length in runs) > REPAIRABLE_RUN or fixed.mean() > 0.25:
            raise OpeningNotFound('discontinuous', f'{int(fixed.sum())} of {count} opening points are spikes (farther '
                                                   f'than {config.spike_spacing_ratio} spacings from their neighbours), '
                                                   f'{max(length for _, length in runs)} in a row')
        repaired[worst] = (repaired[worst - 1] + repaired[(worst + 1) % count]) / 2


def _midpoint_deviation(ordered):
    """Per point, its distance from the midpoint of its two neighbours, and the median spacing."""
    previous, following = np.roll(ordered, 1, axis=0), np.roll(ordered, -1, axis=0)
    spacing = max(float(np.median(np.linalg.norm(following - ordered, axis=1))), 1e-9)
    return np.linalg.norm(ordered - (previous + following) / 2, axis=1), spacing


def _cyclic_runs(flags):
    """[(start, length)] of the runs of True in a cyclic boolean array (not all True)."""
    count = len(flags)
    if flags.all():
        return [(0, count)]
    shift = int(np.argmin(flags))              # start at a False so no run wraps
    rolled = np.roll(flags, -shift)
    runs, start = [], None
    for index, flag in enumerate(np.append(rolled, False)):
        if flag and start is None:
            start = index
        elif not flag and start is not None:
            runs.append(((start + shift) % count, index - start))
            start = None
    return runs
