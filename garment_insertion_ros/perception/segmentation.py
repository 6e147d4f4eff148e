"""Pixel masks for the garment (colour + depth) and the body (depth only, captured before the task).

Colour thresholds are in OpenCV's HSV (H in 0..179, S and V in 0..255). A hue range whose lower bound is
above its upper bound wraps around 0, which is what a red garment needs.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from .inputs import valid_depth_mask


def to_hsv(rgb):
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)


@dataclass(frozen=True)
class HsvRange:
    lower: tuple  # (h, s, v)
    upper: tuple

    def mask(self, hsv):
        """Boolean mask of the pixels of an HSV image (see ``to_hsv``) inside this range."""
        (h_lo, s_lo, v_lo), (h_hi, s_hi, v_hi) = self.lower, self.upper
        if h_lo <= h_hi:
            hit = cv2.inRange(hsv, (h_lo, s_lo, v_lo), (h_hi, s_hi, v_hi))
        else:  # hue interval wraps around 0 (reds)
            hit = (cv2.inRange(hsv, (h_lo, s_lo, v_lo), (179, s_hi, v_hi))
                   | cv2.inRange(hsv, (0, s_lo, v_lo), (h_hi, s_hi, v_hi)))
        return hit > 0


def bounding_window(mask, margin_px):
    """(top, bottom, left, right) of the mask's bounding box grown by ``margin_px``, clipped to the image;
    None for an empty mask."""
    rows = np.flatnonzero(mask.any(axis=1))
    if not len(rows):
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    height, width = mask.shape
    return (max(rows[0] - margin_px, 0), min(rows[-1] + margin_px + 1, height),
            max(cols[0] - margin_px, 0), min(cols[-1] + margin_px + 1, width))


def depth_range_mask(depth, depth_range):
    near, far = depth_range
    valid = valid_depth_mask(depth)
    with np.errstate(invalid='ignore'):
        return valid & (depth >= near) & (depth <= far)


def close_gaps(mask, kernel_px):
    """Morphological closing with an elliptic kernel: bridges gaps narrower than ``kernel_px``."""
    return _morphology(mask, cv2.MORPH_CLOSE, kernel_px)


def dilate(mask, kernel_px):
    """Dilation with an elliptic kernel: joins the pieces of a line thinner than the kernel across
    breaks narrower than ``kernel_px``, which a closing cannot do."""
    return _morphology(mask, cv2.MORPH_DILATE, kernel_px)


def _morphology(mask, operation, kernel_px):
    if kernel_px <= 1:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel_px, kernel_px))
    return cv2.morphologyEx(mask.astype(np.uint8), operation, kernel) > 0


def garment_mask(hsv, depth, colour, depth_range, closing_px=3):
    """Pixels of the garment colour (an HsvRange or several: a striped or two-tone garment) inside the
    depth range.

    Pixels without depth stay in the mask (a dropped depth return on the cloth must not punch a hole
    that looks like a second opening); they are skipped later when back-projecting. A small closing
    bridges single-pixel gaps from noise."""
    with np.errstate(invalid='ignore'):
        in_range = ~valid_depth_mask(depth) | ((depth >= depth_range[0]) & (depth <= depth_range[1]))
    return _morphology(colour_mask(hsv, _ranges(colour)) & in_range, cv2.MORPH_CLOSE, closing_px)


def _ranges(colour):
    return (colour,) if isinstance(colour, HsvRange) else tuple(colour)


def depth_discontinuities(depth, jump_m=0.01, jump_ratio=0.02):
    """Pixels with valid depth next to (8-neighbourhood) a valid pixel whose depth differs by more than
    ``jump_m + jump_ratio * z``: the edges where a real camera returns mixed ("flying") depths, which
    lie anywhere between the front surface and what is behind it. Their depth is not to be trusted."""
    valid = valid_depth_mask(depth)
    z = np.where(valid, depth, 0.0).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    highest = cv2.dilate(z, kernel)
    lowest = -cv2.dilate(np.where(valid, -z, -np.float32(1e9)).astype(np.float32), kernel)
    jump = jump_m + jump_ratio * z
    return valid & ((highest - z > jump) | (z - lowest > jump))


def dilated(mask, margin_px):
    """``mask`` grown by ``margin_px`` pixels (a square kernel): e.g. the anti-aliased fringe of the
    garment, whose mixed colour no longer matches the garment's."""
    if margin_px <= 0:
        return mask
    kernel = np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8)
    return cv2.dilate(mask.astype(np.uint8), kernel) > 0


def body_mask(depth, depth_range, exclude=None, closing_px=7, edges=None, min_area_px=50, gate_margin_m=0.05,
              gate_gap_m=0.1, hidden_bridge_px=0):
    """The body's pixels, not counting ``exclude`` pixels (the garment and the grippers).

    With ``edges`` (the depth discontinuities) the body is first told from the floor or wall behind it by
    depth: the depths of the pixels off the discontinuities fall into clusters separated by empty gaps of
    at least ``gate_gap_m`` (a few stray pixels do not fill a gap), and the body is the nearest cluster
    of at least ``min_area_px`` pixels; its depths +- ``gate_margin_m`` gate the mask (what is farther is
    the background, also the mixed pixels between the body's silhouette and it). The largest connected
    region of valid depth within that gate and ``depth_range`` then gets a closing, which fills what lies
    in front of the body but is thin in the image (dropped depth pixels, a cloth band crossing the
    silhouette), so the silhouette is the body's own; thin body parts such as fingers survive, unlike with
    an opening. With ``hidden_bridge_px``, ``exclude`` pixels enclosed by the body (a closing that wide,
    kept to those pixels) count as body too: a wide band lying across the body hides it, it does not cut it."""
    mask = depth_range_mask(depth, depth_range)
    if exclude is not None:
        mask &= ~exclude
    if edges is not None:
        gate = nearest_depth_cluster(depth[mask & ~edges], min_area_px, gate_gap_m)
        if gate is not None:
            mask &= depth_range_mask(depth, (gate[0] - gate_margin_m, gate[1] + gate_margin_m))
    mask = close_gaps(mask, closing_px)   # before choosing: a band across the body must not split it
    if exclude is not None and hidden_bridge_px > 1:
        mask |= close_gaps(mask, hidden_bridge_px) & exclude
    return largest_region(mask)


def largest_region(mask):
    """The largest 8-connected region of a boolean mask (all False when empty)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count <= 1:
        return np.zeros_like(mask)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def nearest_depth_cluster(depths, min_count, gap_m, bin_m=0.01):
    """(near, far) of the nearest cluster of at least ``min_count`` depths, clusters being separated by
    runs of at least ``gap_m`` of (nearly) empty ``bin_m`` bins; None when there is none."""
    if len(depths) < min_count:
        return None
    low = float(depths.min())
    counts = np.bincount(((depths - low) / bin_m).astype(int))
    occupied = counts > max(2, 5e-4 * len(depths))     # stray pixels do not bridge a gap
    gap_bins = max(1, int(round(gap_m / bin_m)))
    index, total = 0, len(counts)
    while index < total:
        if not occupied[index]:
            index += 1
            continue
        start, end, empty = index, index, 0
        while index < total and empty < gap_bins:
            if occupied[index]:
                end, empty = index, 0
            else:
                empty += 1
            index += 1
        if counts[start:end + 1].sum() >= min_count:
            return low + start * bin_m, low + (end + 1) * bin_m
    return None


def with_touching_occluders(garment, occluders):
    """Garment mask plus those occluder regions (e.g. grippers) that touch it: the mask to look for the
    opening's contour in, so that a gripper covering the ring does not split it into two blobs."""
    if occluders is None or not occluders.any():
        return garment
    combined = (garment | occluders).astype(np.uint8)
    count, labels = cv2.connectedComponents(combined, connectivity=8)
    touching = np.zeros(count, dtype=bool)
    touching[np.unique(labels[garment])] = True
    touching[0] = False
    return touching[labels]


def colour_mask(hsv, ranges):
    """Union of several HsvRange masks of an HSV image (None when there are none)."""
    masks = [colour_range.mask(hsv) for colour_range in ranges]
    return np.logical_or.reduce(masks) if masks else None

