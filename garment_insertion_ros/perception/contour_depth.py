"""Depth along an image contour, robust to single dropped or flying pixels."""
import numpy as np

from .inputs import valid_depth_mask


def contour_depths(depth, depth_mask, pixels, half_window):
    """Depth per contour pixel: the median of the valid depths of ``depth_mask`` pixels (the object's
    own, e.g. the garment's) within ``half_window`` pixels along the contour (not across it: across a
    band seen at a slant the depth changes quickly). NaN where none of them has depth, e.g. where the
    contour crosses a gripper or a bridged gap."""
    z = depth[pixels[:, 1], pixels[:, 0]].astype(np.float64)
    z[~(depth_mask[pixels[:, 1], pixels[:, 0]] & valid_depth_mask(z))] = np.nan
    if half_window <= 0:
        return z
    window = (np.arange(len(z))[:, None] + np.arange(-half_window, half_window + 1)) % len(z)
    return _row_nanmedian(z[window])


def _row_nanmedian(samples):
    """Median of the finite values of each row, NaN for rows without any (np.nanmedian is 10x slower
    on many short rows)."""
    ordered = np.sort(samples, axis=1)          # NaNs sort last
    valid = np.isfinite(samples).sum(axis=1)
    rows = np.arange(len(samples))
    low = ordered[rows, np.maximum(valid - 1, 0) // 2]
    high = ordered[rows, valid // 2 - (valid == 0)]
    return np.where(valid > 0, (low + high) / 2, np.nan)
