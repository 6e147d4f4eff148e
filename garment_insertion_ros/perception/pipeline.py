"""The stateful perception pipeline: (rgb, depth, intrinsics) -> ordered opening (N_o,3) and body (N_b,3)
point arrays in the camera optical frame, metres.

Usage::

    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    body = pipeline.capture_body(rgb, depth, intrinsics)      # once, before the task starts
    result = pipeline.process(rgb, depth, intrinsics)          # every frame
    result.opening, result.body, result.source, result.timings_ms

Every failure is a ``PerceptionError`` (``InputError`` / ``OpeningNotFound`` / ``BodyNotFound``); the
tracker's state is left untouched by a failed frame, so the next good frame continues the ordering.
"""
from dataclasses import dataclass, field
import time

import numpy as np

from .body import extract_body
from .body_views import body_view
from .calibration import learn_garment_colours
from .config import PerceptionConfig
from .depth_gate import garment_depth_gate
from .errors import InputError
from .inputs import validate_depth, validate_frame
from .geometry import Intrinsics, cropped
from .opening import DepthTrust, extract_opening, trusted_band_points
from .segmentation import (bounding_window, colour_mask, depth_discontinuities, garment_mask, to_hsv,
                           with_touching_occluders)


class OpeningTracker:
    """Keeps the previous frame's ordered opening so that point i stays the same part of the opening."""

    def __init__(self, num_points):
        self.num_points = num_points
        self.previous = None

    def reset(self, reference=None):
        """Forget the history; an optional (N_o,3) reference opening in the order the caller uses (e.g.
        the simulator's or the first frame's) fixes start and direction of the next frame's ordering."""
        if reference is not None:
            reference = np.asarray(reference, dtype=np.float64)
            if reference.shape != (self.num_points, 3) or not np.all(np.isfinite(reference)):
                raise InputError(f'reference opening must be finite ({self.num_points}, 3), got {reference.shape}')
        self.previous = reference

    def update(self, ordered):
        self.previous = ordered
        return ordered


@dataclass
class PerceptionResult:
    opening: np.ndarray              # (N_o,3) ordered, camera frame
    body: np.ndarray                 # (N_b,3) camera frame, or None before capture_body
    source: str                      # 'inner' (hole contour), 'ring_points', 'outer' or 'band_tour' (fallbacks)
    timings_ms: dict = field(default_factory=dict)


@dataclass
class _GarmentView:
    depth: np.ndarray
    mask: np.ndarray
    intrinsics: Intrinsics
    topology: np.ndarray
    trust: DepthTrust


class PerceptionPipeline:
    def __init__(self, config=None):
        self.config = config or PerceptionConfig()
        self.tracker = OpeningTracker(self.config.opening.num_points)
        self.body = None

    def reset(self, reference_opening=None):
        self.tracker.reset(reference_opening)

    def calibrate_garment(self, rgb, depth, intrinsics, grippers):
        """Learn the garment's colour ranges from this frame's pixels around ``grippers`` (G,3) camera
        frame (``calibration.py``) and use them from now on; the body is to be captured again (its
        exclusion mask depends on the garment's colour) and the ordering starts afresh. Returns the
        LearnedColours; a CalibrationError leaves everything as it was."""
        learned = learn_garment_colours(rgb, depth, intrinsics, self._checked_grippers(grippers),
                                        self.config.garment.occluders)
        self.config = self.config.with_garment(**learned.garment_overrides())
        self.body = None
        self.tracker.reset()
        return learned

    def capture_body(self, rgb, depth, intrinsics, side_frames=()):
        """Segment the body by depth (garment- and gripper-coloured pixels excluded when rgb is given, their
        fringe too when measuring depth) and keep it. ``side_frames``: (rgb, depth, intrinsics,
        camera_T_view) of cameras beside the body, the same moment, ``camera_T_view`` moving their optical
        frame into this one's: with ``body.carve_with_side_cameras`` they carve what they see through and add
        the surface they see (``body_views.py``); without it they are not used."""
        intrinsics, exclude = self._body_frame(rgb, depth, intrinsics)
        views = []
        for side_rgb, side_depth, side_intrinsics, camera_T_view in \
                (side_frames if self.config.body.carve_with_side_cameras else ()):
            side_intrinsics, side_exclude = self._body_frame(side_rgb, side_depth, side_intrinsics)
            views.append(body_view(side_depth, side_intrinsics, camera_T_view, self.config.body, self.config.depth,
                                   exclude=side_exclude))
        self.body = extract_body(depth, intrinsics, self.config.body, exclude=exclude, depth_config=self.config.depth,
                                 views=views)
        return self.body

    def _body_frame(self, rgb, depth, intrinsics):
        """The checked intrinsics of a frame of the body, and its pixels of the garment's or grippers'
        colours (at any depth: the body's gate is its own), or None without rgb."""
        if rgb is None:
            validate_depth(depth)
            return Intrinsics.from_any(intrinsics), None
        intrinsics = validate_frame(rgb, depth, intrinsics)
        garment = self.config.garment
        hsv = to_hsv(rgb)
        exclude = colour_mask(hsv, garment.colour)
        occluders = colour_mask(hsv, garment.occluders)
        if occluders is not None:
            exclude |= occluders
        return intrinsics, exclude

    def process(self, rgb, depth, intrinsics, anchors=None, grippers=None, extra_band_points=None):
        """One frame -> PerceptionResult. ``anchors`` = (indices (A,), positions (A,3) camera frame):
        the grasped points' indices in the opening ordering and the grippers' positions, which pin
        those indices (the controller's gripper_indices stay true). ``grippers`` (G,3) camera frame
        (default: the anchors' positions): where the garment is held, which gates its depth
        (``depth_gate.py``); without either, the gate comes from the garment-coloured pixels' depths.
        ``extra_band_points`` (K,3) in this camera's frame: the band as other cameras see it
        (``band_points`` of their frames, moved into this one), used where this camera sees too little of
        the band for the hole's contour (the ``ring_points`` centre line)."""
        timings = {}
        start = time.perf_counter()
        intrinsics = validate_frame(rgb, depth, intrinsics)
        anchors = self._checked_anchors(anchors)
        grippers = self._checked_grippers(grippers if grippers is not None else
                                          (anchors[1] if anchors is not None else None))
        extra = self._checked_points(extra_band_points, 'extra_band_points')
        view = self._segment(rgb, depth, intrinsics, grippers, self.body)
        timings['segmentation'] = _elapsed_ms(start)
        opening, source = extract_opening(view.depth, view.mask, view.intrinsics, self.config.opening,
                                          self.tracker.previous, view.topology, anchors, view.trust, extra)
        self.tracker.update(opening)
        timings['total'] = _elapsed_ms(start)
        timings['opening'] = timings['total'] - timings['segmentation']
        return PerceptionResult(opening.copy(), self.body, source, timings)

    def band_points(self, rgb, depth, intrinsics, grippers=None):
        """The garment's pixels of one frame that perception trusts (segmented and depth-gated as in
        ``process``, mixed pixels left out), back-projected: (M,3) in that frame's camera frame, metres. For
        a second camera: its points, moved into the first camera's frame, are ``process``'s
        ``extra_band_points``. Nothing of the pipeline's state changes."""
        intrinsics = validate_frame(rgb, depth, intrinsics)
        # no body gate: self.body is in the first camera's frame
        view = self._segment(rgb, depth, intrinsics, self._checked_grippers(grippers), body=None)
        return trusted_band_points(view.depth, view.mask, view.intrinsics, view.trust)

    def _segment(self, rgb, depth, intrinsics, grippers, body):
        """The garment's mask, cropped to its surroundings, with what the opening search reads from it;
        ``grippers`` and ``body`` in this frame's camera frame gate the garment's depth."""
        garment = self.config.garment
        hsv = to_hsv(rgb)
        coloured = colour_mask(hsv, garment.colour)
        gate = garment_depth_gate(depth, coloured, garment, grippers, body)
        mask = garment_mask(hsv, depth, garment.colour, gate, garment.closing_px)
        window = bounding_window(mask, garment.roi_margin_px)
        if window is not None:   # the rest only looks at the garment's surroundings
            top, bottom, left, right = window
            hsv, depth, mask = hsv[top:bottom, left:right], depth[top:bottom, left:right], mask[top:bottom, left:right]
            intrinsics = cropped(intrinsics, left, top, right - left, bottom - top)
        topology = with_touching_occluders(mask, colour_mask(hsv, garment.occluders))
        depth_config = self.config.depth
        trust = DepthTrust(~depth_discontinuities(depth, depth_config.jump_m, depth_config.jump_ratio), depth_config)
        return _GarmentView(depth, mask, intrinsics, topology, trust)

    def _checked_anchors(self, anchors):
        if anchors is None:
            return None
        indices, positions = (np.asarray(part) for part in anchors)
        count = self.config.opening.num_points
        if (indices.ndim != 1 or positions.shape != (len(indices), 3) or not len(indices)
                or not np.all(np.isfinite(positions)) or np.any((indices < 0) | (indices >= count))
                or len(set(indices.tolist())) != len(indices)):
            raise InputError(f'anchors must be distinct indices in [0, {count}) and finite (A, 3) positions, '
                             f'got indices {indices.tolist()} and positions of shape {positions.shape}')
        return indices.astype(int), positions.astype(np.float64)

    @staticmethod
    def _checked_points(points, name):
        """None, or ``points`` as finite (K, 3) float64; else an InputError naming ``name``."""
        if points is None:
            return None
        points = np.asarray(points, np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
            raise InputError(f'{name} must be finite (K, 3) positions, got shape {points.shape}')
        return points

    @classmethod
    def _checked_grippers(cls, grippers):
        return cls._checked_points(grippers, 'grippers')


def _elapsed_ms(start):
    return (time.perf_counter() - start) * 1e3
