"""Learning the garment's colour from one frame: the pixels around the grippers, which hold the garment.

Samples: the pixels within ``radius_m`` (3-D distance, from their depth) of a gripper's position (camera
frame, known from the robot), without the grippers' own colour (the occluder ranges). Within ``radius_m``
of the grasped point there is mostly cloth; the floor behind is far, the body is kept away from the
grippers by the command guard's clearance.

Colours: the chromatic samples (S >= ``MIN_CHROMA_S``) are grouped by hue (a circular histogram,
smoothed); its highest peak is the garment's main colour, a second peak holding at least
``min_share`` of the samples a second colour (stripes, two tones). Bright achromatic samples (white
stripes) holding ``min_share`` form a colour too. Each colour's range spans its samples' hues (2nd to 98th
percentile, widened by ``HUE_MARGIN``), saturation and value from a fraction of their low percentiles up,
so shading and the cloth's folds stay in.
"""
from dataclasses import dataclass

import numpy as np

from .errors import PerceptionError
from .geometry import back_project, project
from .inputs import valid_depth_mask, validate_frame
from .segmentation import colour_mask, to_hsv

MIN_CHROMA_S = 60        # below: grey / white, hue meaningless
HUE_MARGIN = 4
MIN_SAMPLES = 30
PEAK_HALF_WIDTH = 12     # hues within this of a peak belong to it


class CalibrationError(PerceptionError):
    """The garment's colour cannot be learned from this frame (the message says why)."""


@dataclass(frozen=True)
class LearnedColours:
    ranges: tuple          # ((lower (h, s, v), upper (h, s, v)), ...), the main colour first
    samples: int           # pixels looked at
    shares: tuple          # share of the samples per range

    def garment_overrides(self):
        """PerceptionConfig overrides for the garment section."""
        (lower, upper), *extra = self.ranges
        return {'hsv_lower': list(lower), 'hsv_upper': list(upper),
                'extra_hsv_ranges': [[list(lo), list(hi)] for lo, hi in extra]}


def learn_garment_colours(rgb, depth, intrinsics, grippers, occluders=(), radius_m=None, min_share=0.2):
    """LearnedColours of the garment held by ``grippers`` (G,3) camera frame; CalibrationError when
    too few pixels or no colour stands out. ``radius_m`` default: 15 % of the grippers' distance, at
    least 20 mm."""
    intrinsics = validate_frame(rgb, depth, intrinsics)
    grippers = np.asarray(grippers, np.float64).reshape(-1, 3)
    if not len(grippers) or not np.all(np.isfinite(grippers)) or np.any(grippers[:, 2] <= 0):
        raise CalibrationError(f'need the grippers in front of the camera, got {grippers.tolist()}')
    if radius_m is None:
        separation = float(np.linalg.norm(grippers.max(axis=0) - grippers.min(axis=0)))
        radius_m = max(0.02, 0.15 * separation)
    hsv = to_hsv(rgb)
    usable = valid_depth_mask(depth)
    hidden = colour_mask(hsv, occluders)
    if hidden is not None:
        usable &= ~hidden
    picked = np.zeros(depth.shape, bool)
    for gripper in grippers:
        picked |= _near(depth, usable, intrinsics, gripper, radius_m)
    samples = hsv[picked].astype(np.int64)
    if len(samples) < MIN_SAMPLES:
        raise CalibrationError(f'only {len(samples)} pixels with depth within {1000 * radius_m:.0f} mm of the '
                               f'grippers (need {MIN_SAMPLES}): is the garment held and in view?')
    ranges, shares = [], []
    chromatic = samples[samples[:, 1] >= MIN_CHROMA_S]
    for peak in _hue_peaks(chromatic[:, 0], min_share * len(samples)):
        members = chromatic[_hue_distance(chromatic[:, 0], peak) <= PEAK_HALF_WIDTH]
        ranges.append(_chromatic_range(members, peak))
        shares.append(len(members) / len(samples))
    bright = samples[(samples[:, 1] < MIN_CHROMA_S) & (samples[:, 2] >= 130)]
    if len(bright) >= min_share * len(samples):
        ranges.append(_white_range(bright))
        shares.append(len(bright) / len(samples))
    if not ranges:
        raise CalibrationError(f'no colour holds {100 * min_share:.0f} % of the {len(samples)} pixels around the '
                               'grippers (a grey or dark garment cannot be told from its surroundings by colour)')
    order = np.argsort(shares)[::-1]
    return LearnedColours(tuple(ranges[i] for i in order), len(samples), tuple(float(shares[i]) for i in order))


def _near(depth, usable, intrinsics, point, radius_m):
    """Pixels whose back-projected point lies within ``radius_m`` of ``point``."""
    height, width = depth.shape
    u, v = project(np.asarray(point, np.float64)[None], intrinsics)[0]
    # pinhole reach, doubled for a distorted image (a lens stretches the image of the sphere unevenly)
    reach = int(np.ceil(radius_m * intrinsics.fx / max(point[2] - radius_m, 1e-3) * (2 if intrinsics.distorted else 1))) + 1
    left, right = max(int(u) - reach, 0), min(int(u) + reach + 1, width)
    top, bottom = max(int(v) - reach, 0), min(int(v) + reach + 1, height)
    near = np.zeros(depth.shape, bool)
    if left >= right or top >= bottom:
        return near
    rows, cols = np.mgrid[top:bottom, left:right]
    inside = usable[top:bottom, left:right]
    points = back_project(cols[inside], rows[inside], depth[top:bottom, left:right][inside], intrinsics)
    close = np.linalg.norm(points - point, axis=1) <= radius_m
    near[rows[inside][close], cols[inside][close]] = True
    return near


def _hue_distance(hues, peak):
    difference = np.abs(np.asarray(hues) - peak) % 180
    return np.minimum(difference, 180 - difference)


def _hue_peaks(hues, min_count):
    """Up to two hue peaks (OpenCV hue 0..179, circular) holding at least ``min_count`` samples each."""
    if not len(hues):
        return []
    histogram = np.bincount(hues, minlength=180)[:180].astype(float)
    smooth = sum(np.roll(histogram, shift) for shift in range(-3, 4))
    peaks = []
    for _ in range(2):
        peak = int(np.argmax(smooth))
        held = int(np.sum(_hue_distance(hues, peak) <= PEAK_HALF_WIDTH))
        if held < min_count:
            break
        peaks.append(peak)
        smooth[_hue_distance(np.arange(180), peak) <= 2 * PEAK_HALF_WIDTH] = 0
    return peaks


def _chromatic_range(members, peak):
    offsets = ((members[:, 0] - peak + 90) % 180) - 90          # hue relative to the peak, -90..89
    low, high = np.percentile(offsets, [2, 98])
    h_low = int(np.floor(peak + low - HUE_MARGIN)) % 180
    h_high = int(np.ceil(peak + high + HUE_MARGIN)) % 180
    s_low = int(max(MIN_CHROMA_S, 0.75 * np.percentile(members[:, 1], 5)))
    v_low = int(max(30, 0.6 * np.percentile(members[:, 2], 2)))
    return (h_low, s_low, v_low), (h_high, 255, 255)


def _white_range(members):
    s_high = int(min(MIN_CHROMA_S - 1, max(25, np.percentile(members[:, 1], 98) + 10)))
    v_low = int(max(130, 0.85 * np.percentile(members[:, 2], 5)))
    return (0, 0, v_low), (179, s_high, 255)
