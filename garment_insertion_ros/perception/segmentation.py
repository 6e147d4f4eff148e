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
    """Pixels of the garment colour inside the depth range.

    Pixels without depth stay in the mask (a dropped depth return on the cloth must not punch a hole
    that looks like a second opening); they are skipped later when back-projecting. A small closing
    bridges single-pixel gaps from noise."""
    with np.errstate(invalid='ignore'):
        in_range = ~valid_depth_mask(depth) | ((depth >= depth_range[0]) & (depth <= depth_range[1]))
    return _morphology(colour.mask(hsv) & in_range, cv2.MORPH_CLOSE, closing_px)


def body_mask(depth, depth_range, exclude=None, closing_px=7):
    """The largest connected region of valid depth in the body's depth range, not counting ``exclude``
    pixels (the garment and the grippers). A closing then fills what lies in front of the body but is
    thin in the image (dropped depth pixels, a cloth band crossing the silhouette), so the silhouette is
    the body's own; thin body parts such as fingers survive, unlike with an opening."""
    mask = depth_range_mask(depth, depth_range)
    if exclude is not None:
        mask &= ~exclude
    mask = close_gaps(mask, closing_px)   # before choosing: a band across the body must not split it
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count <= 1:
        return np.zeros_like(mask)
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == largest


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

