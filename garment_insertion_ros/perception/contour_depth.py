"""Depth along an image contour, robust to dropped, noisy and mixed ("flying") pixels.

A contour lies on an object's edge in the image, which is where a real camera's depth is least to be
trusted: a pixel there may carry a mix of the object's depth and the depth behind it (anywhere between
the two), or nothing. So the depth of a contour pixel comes from the object's own pixels around it:

1. a reference depth per contour pixel: the mode of the depths of the object's pixels (``member``) in a
   square window of ``radius_px`` around it - those not on a depth discontinuity (``reliable``) when
   there are at least three of them, else all - found as the depth with the most others within
   ``tolerance_m`` of it (mixed pixels are spread out between the surfaces, the object's own depths
   cluster), then the median of the depths within ``tolerance_m`` of it;
2. the contour pixel's own depth where it is an object pixel whose depth lies within the span of those
   window depths near the reference (within ``3 * tolerance_m`` of it) widened by ``tolerance_m`` - on a
   curved body the silhouette lies a little behind the pixels inside it, a mixed pixel lies far behind
   (or in front) - else the reference;
3. the median of those along the contour (``half_window`` pixels either side);
4. a continuity check along the contour: a depth farther than ``tolerance_m`` from the running median of
   its ``4 * half_window + 1`` neighbours along the contour is dropped (NaN).

NaN where no object pixel with depth is near (on a gripper, in a bridged gap): callers drop those pixels.
"""
import numpy as np

from .inputs import valid_depth_mask


def contour_depths(depth, depth_mask, pixels, half_window, reliable=None, radius_px=0, tolerance_m=0.015,
                   replace=True):
    """Depth per contour pixel (K,) (see the module docstring). ``depth_mask``: the object's pixels;
    ``reliable``: pixels whose depth is trustworthy (e.g. not on a depth discontinuity; default all);
    ``radius_px`` 0 keeps only steps 3 (the along-contour median of the contour pixels' own depths).
    ``replace`` False: a pixel whose own depth is not accepted in step 2 gets NaN instead of the reference
    (on a curved body's silhouette the pixels inside lie nearer; interpolating along the contour is better)."""
    rows, cols = pixels[:, 1], pixels[:, 0]
    z = depth[rows, cols].astype(np.float64)
    own = depth_mask[rows, cols] & valid_depth_mask(z)
    z[~own] = np.nan
    if radius_px > 0:
        reference, low, high = window_reference(depth, depth_mask, pixels, radius_px, tolerance_m, reliable)
        with np.errstate(invalid='ignore'):
            agrees = (z >= low - tolerance_m) & (z <= high + tolerance_m)
        z = np.where(agrees, z, reference if replace else np.nan)
    if half_window > 0 and len(z):
        window = (np.arange(len(z))[:, None] + np.arange(-half_window, half_window + 1)) % len(z)
        z = _row_nanmedian(z[window])
        if radius_px > 0:
            wide = 4 * half_window
            window = (np.arange(len(z))[:, None] + np.arange(-wide, wide + 1)) % len(z)
            running = _row_nanmedian(z[window])
            z[np.abs(z - running) > tolerance_m] = np.nan
    return z


def occluded_edge(depth, depth_mask, pixels, z, half_window, margin):
    """True for contour pixels (K,2) at depths ``z`` beside a pixel outside ``depth_mask`` (the object)
    nearer to the camera than the object by more than ``margin``: there the mask's edge is the outline of
    something in front (the body or an arm in front of the garment, the garment on the body), not the
    object's own edge."""
    height, width = depth.shape
    offsets = np.arange(-half_window, half_window + 1)
    du, dv = np.meshgrid(offsets, offsets)
    u = np.clip(pixels[:, 0:1] + du.ravel(), 0, width - 1)
    v = np.clip(pixels[:, 1:2] + dv.ravel(), 0, height - 1)
    around = depth[v, u].astype(np.float64)
    foreign = ~depth_mask[v, u] & valid_depth_mask(around)
    nearest_foreign = np.where(foreign, around, np.inf).min(axis=1)
    return nearest_foreign < z - margin


def window_reference(depth, member, pixels, radius_px, tolerance_m, reliable=None):
    """Per pixel (K,2): the mode-seeking robust depth of the ``member`` pixels in its square window, and
    the lowest and highest of those window depths within ``3 * tolerance_m`` of it (NaN: no member)."""
    height, width = depth.shape
    offsets = np.arange(-radius_px, radius_px + 1)
    du, dv = np.meshgrid(offsets, offsets)
    u = pixels[:, 0:1] + du.ravel()
    v = pixels[:, 1:2] + dv.ravel()
    inside = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    u, v = np.clip(u, 0, width - 1), np.clip(v, 0, height - 1)
    samples = depth[v, u].astype(np.float64)
    usable = inside & member[v, u] & valid_depth_mask(samples)
    if reliable is not None:
        trusted = usable & reliable[v, u]
        usable = np.where(trusted.sum(axis=1, keepdims=True) >= 3, trusted, usable)
    samples[~usable] = np.nan
    reference = robust_mode(samples, tolerance_m)
    with np.errstate(invalid='ignore'):
        near = np.where(np.abs(samples - reference[:, None]) <= 3 * tolerance_m, samples, np.nan)
    with np.errstate(all='ignore'):
        low = np.where(np.isfinite(reference), np.nanmin(np.where(np.isfinite(near), near, np.inf), axis=1), np.nan)
        high = np.where(np.isfinite(reference), np.nanmax(np.where(np.isfinite(near), near, -np.inf), axis=1), np.nan)
    return reference, low, high


def robust_mode(samples, tolerance_m):
    """Per row of (K, n) samples (NaN = none): the median of the samples within ``tolerance_m`` of the
    sample with the most others within ``tolerance_m`` (ties: the nearest depth); NaN for empty rows.

    Rows are sorted once; the counts within +- tolerance come from one search in the flattened rows,
    each row shifted by its own offset so they stay apart (O(K n log n), not O(K n^2))."""
    rows, width = samples.shape
    if not rows or not width:
        return np.full(rows, np.nan)
    finite = np.isfinite(samples)
    top = float(np.nanmax(np.abs(samples))) if finite.any() else 0.0
    spacing = 4 * (top + tolerance_m) + 1.0            # rows lie [r * spacing, r * spacing + 2 top + ...]
    filler = 2 * top + 2 * tolerance_m + 0.5          # a missing sample: far from every real one
    ordered = np.sort(np.where(finite, samples, filler), axis=1)
    count = finite.sum(axis=1)
    offset = (np.arange(rows) * spacing)[:, None]
    flat = (ordered + offset).ravel()
    shifted = ordered + offset
    support = (np.searchsorted(flat, shifted + tolerance_m, side='right')
               - np.searchsorted(flat, shifted - tolerance_m, side='left'))
    real = np.arange(width)[None, :] < count[:, None]
    # Ties go to the nearer depth: a mixed pixel lies behind the surface it belongs to, not in front.
    ranked = np.where(real, support - 1e-6 * (np.arange(width)[None, :] / width), -1.0)
    best = np.argmax(ranked, axis=1)
    chosen = shifted[np.arange(rows), best]
    low = np.searchsorted(flat, chosen - tolerance_m, side='left')
    high = np.searchsorted(flat, chosen + tolerance_m, side='right')   # members: flat[low:high], sorted
    middle_low, middle_high = flat[(low + high - 1) // 2], flat[(low + high) // 2]
    result = (middle_low + middle_high) / 2 - offset[:, 0]
    result[count == 0] = np.nan
    return result


def _row_nanmedian(samples):
    """Median of the finite values of each row, NaN for rows without any (np.nanmedian is 10x slower
    on many short rows)."""
    ordered = np.sort(samples, axis=1)          # NaNs sort last
    valid = np.isfinite(samples).sum(axis=1)
    rows = np.arange(len(samples))
    low = ordered[rows, np.maximum(valid - 1, 0) // 2]
    high = ordered[rows, valid // 2 - (valid == 0)]
    return np.where(valid > 0, (low + high) / 2, np.nan)
