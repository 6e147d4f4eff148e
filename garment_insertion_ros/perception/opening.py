"""Opening extraction: garment mask -> inner contour -> 3-D points -> filtered, smoothed cloud.

Contour choice (OpenCV ``findContours`` with the two-level ``RETR_CCOMP`` hierarchy):

* The garment should be one blob: blobs smaller than ``min_contour_area_px`` are noise, and so are blobs
  below ``min_relative_area`` of the largest; no blob at all -> ``OpeningNotFound('no_contour')``.
  Several blobs (after bridging gaps, see below): if none has a hole they are the arcs of one ring
  broken where its band is seen edge-on -> the ``ring_points`` fallback below; if one of them is a
  closed loop the frame is ambiguous -> ``OpeningNotFound('several_contours')``.
* The opening is the hole of that blob (its inner contour). Two comparable holes (e.g. a ring
  twisted into a figure eight) -> ``OpeningNotFound('several_holes')``.
* A ring seen along its axis (the hand scenes: the camera in front of the hand, the sleeve upright
  between them) shows only the band's edge: a line about a pixel thin with breaks of a few pixels. A
  closing cannot bridge those (its kernel passes beside a line thinner than itself), so when the
  closings leave no hole the mask is dilated instead (``bridge_line_gaps_px``, smallest first) until it
  is one blob with one hole, and that blob's contours are mapped back to the nearest garment pixels.
* Only pieces of a line too thin for any blob area that no dilation closes into a loop (part of a ring
  seen edge-on is hidden, e.g. behind the hand inside it): with at least ``min_line_pixels`` garment
  pixels, the ``ring_points`` fallback below (its chords bridge the hidden part), else ``no_contour``.
* A hole whose contour keeps less than ``min_visible_hole_fraction`` of its pixels (mostly the outline
  of the body in front of the band's inner edge, or no depth) is not used: ``source='ring_points'``.
* No hole visible, two fallbacks, told apart by how much of its convex hull the blob fills:
  - a thin blob (fill < ``ring_fill_ratio``: a ring broken where its band is seen edge-on, or a ring seen
    nearly edge-on as a whole): all its pixels are back-projected and averaged per angular sector
    around their centroid in their best-fit plane -> ``source='ring_points'``, the band's centre line;
  - a filled blob (the hole hidden behind the cloth): its outer contour -> ``source='outer'``.
  Callers can weigh a fallback frame by ``source``.

With ``contour: midline`` the hole's and the outer contour's ordered points are averaged, which gives the
middle of the cloth band instead of its inner edge.

Contours are searched in a "topology" mask: the garment plus the grippers touching it, closed with
wider and wider kernels (``bridge_gaps_px``) until it is one blob, so that a part of the band seen
edge-on (thinner than a pixel, so not rendered or not measured) does not break the ring into arcs.
Depth is read from garment pixels only (``contour_depth.py``): each contour pixel takes a robust depth of
the garment's own pixels around it (their mode, those on a depth discontinuity left out: a real camera's
mixed pixels on the cloth's edge), then the median along the contour and a continuity check; contour
pixels without any (on a gripper, in a bridged gap) are dropped, and so are pixels where something
nearer than the garment lies just across the edge (an occluder's outline, e.g. the body in front of the
band); the resampling interpolates across such gaps. The points are back-projected, voxel-downsampled, cleaned by
Open3D's statistical outlier removal and the continuity check around the ring (``continuity.py``), and
smoothed by MLS (see ``mls.py``); the ordered result is checked for spikes once more.
"""
from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d

from .band_tour import centre_line_tour, gaps_to_curve
from .config import DepthConfig
from .continuity import check_ring, remove_ring_outliers
from .errors import OpeningNotFound
from .geometry import back_project
from .inputs import valid_depth_mask
from .contour_depth import contour_depths, occluded_edge, window_reference
from .mls import mls_smooth
from .ordering import angular_bin_medians, ordered_opening
from .segmentation import close_gaps, dilate


@dataclass(frozen=True)
class OpeningContours:
    outer: np.ndarray    # (K,2) int (u=column, v=row) pixels of the garment blob's outer contour; None
                         # for a ring broken into several arcs
    hole: np.ndarray     # (K,2) pixels of the hole's contour, or None when no hole is visible
    fill_ratio: float    # blob area / area of its convex hull (0 for a broken ring)
    dilation_px: int = 0  # > 0: found in the mask dilated by this many pixels (a thin broken line)

    @property
    def broken_ring(self):
        return self.outer is None


def find_opening_contours(mask, config):
    """The garment blob's outer contour and its hole in a boolean mask (see the module docstring).

    The mask is closed with each of ``config.bridge_gaps_px`` in turn until the garment is one blob: a
    band seen edge-on over a stretch renders as nothing there and breaks the ring into arcs. If it
    stays several blobs and none of them has a hole, they are taken for the arcs of one ring; if one
    has a hole, there may be two garments (or another loop) in view and the frame is ambiguous.

    When that leaves no hole, the mask is dilated with each of ``config.bridge_line_gaps_px`` in turn
    (see ``_dilated_opening_contours``): a ring seen along its axis is a line about a pixel thin with
    breaks in it, which no closing can bridge (the kernel passes beside a line thinner than itself)."""
    if not mask.any():
        raise OpeningNotFound('no_garment_pixels', 'no pixel of the garment colour in its depth range')
    found, too_small = None, None
    for kernel_px in config.bridge_gaps_px:
        try:
            blobs = _Blobs(close_gaps(mask, kernel_px), config)
        except OpeningNotFound as error:   # only specks, or pieces of a line too thin to have an area
            too_small = error
            break
        if len(blobs.significant) == 1:
            found = blobs.opening_contours(blobs.significant[0])
            break
    if found is not None and found.hole is not None:
        return found
    bridged = _dilated_opening_contours(mask, config)
    if bridged is not None:
        return bridged
    if too_small is not None:
        if mask.sum() >= config.min_line_pixels:
            # Only pieces of a thin line, too thin for any blob area, and no dilation closes them into a
            # loop (part of the ring is hidden, e.g. behind the hand inside it): the broken-ring fallback.
            return OpeningContours(None, None, 0.0)
        raise too_small
    if found is not None:
        return found
    if not any(blobs.holes_of(blob) for blob in blobs.significant):
        return OpeningContours(None, None, 0.0)
    sizes = ', '.join(f'{blobs.areas[i]:.0f}' for i in blobs.significant)
    raise OpeningNotFound('several_contours', f'{len(blobs.significant)} garment blobs of comparable area '
                                              f'({sizes} px), at least one a closed loop; expected one')


def _dilated_opening_contours(mask, config):
    """The opening of a garment drawn as a thin broken line (a band seen edge-on all around, e.g. a
    sleeve seen along the arm), or None.

    The mask is dilated with each of ``config.bridge_line_gaps_px`` in turn (smallest first) until it
    is one blob with one hole; the dilated blob's hole and outer contours are then mapped, pixel by
    pixel, to the nearest pixel of the mask itself, which gives the line's own inner and outer edges
    (with depth) and jumps straight across the breaks. None when no dilation gives one blob with a hole,
    or when one gives several comparable holes (dilating further would merge or close them)."""
    nearest = None
    for kernel_px in config.bridge_line_gaps_px:
        try:
            blobs = _Blobs(dilate(mask, kernel_px), config)
        except OpeningNotFound:            # still too small
            continue
        if len(blobs.significant) != 1:
            continue
        try:
            contours = blobs.opening_contours(blobs.significant[0])
        except OpeningNotFound:    # several holes: not one opening
            return None
        if contours.hole is None:
            continue
        if nearest is None:
            nearest = _NearestPixel(mask)
        return OpeningContours(nearest(contours.outer), nearest(contours.hole), contours.fill_ratio, kernel_px)
    return None


class _NearestPixel:
    """Maps (K,2) (u, v) pixels to the nearest pixel of a boolean mask (Euclidean distance transform),
    consecutive repeats dropped."""

    def __init__(self, mask):
        _, self.labels = cv2.distanceTransformWithLabels((~mask).astype(np.uint8), cv2.DIST_L2, 5,
                                                         labelType=cv2.DIST_LABEL_PIXEL)
        rows, cols = np.nonzero(mask)
        self.pixels = np.zeros((self.labels.max() + 1, 2), dtype=np.int64)
        self.pixels[self.labels[rows, cols]] = np.column_stack([cols, rows])

    def __call__(self, pixels):
        mapped = self.pixels[self.labels[pixels[:, 1], pixels[:, 0]]]
        keep = np.any(mapped != np.roll(mapped, 1, axis=0), axis=1)
        return mapped[keep] if keep.any() else mapped[:1]


class _Blobs:
    """The two-level contour hierarchy of one mask and its blobs that matter."""

    def __init__(self, mask, config):
        self.config = config
        self.contours, hierarchy = cv2.findContours(mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        self.parents = hierarchy[0][:, 3]
        self.areas = np.array([cv2.contourArea(contour) for contour in self.contours])
        outer = [i for i in range(len(self.contours))
                 if self.parents[i] < 0 and self.areas[i] >= config.min_contour_area_px]
        if not outer:
            raise OpeningNotFound('no_contour', f'no garment blob of at least {config.min_contour_area_px} px '
                                                f'(largest {self.areas.max():.0f} px)')
        outer.sort(key=lambda i: -self.areas[i])
        # Blobs much smaller than the largest are specks, not rivals.
        self.significant = [outer[0]] + [i for i in outer[1:]
                                         if self.areas[i] >= config.min_relative_area * self.areas[outer[0]]]

    def holes_of(self, blob):
        holes = [i for i in range(len(self.contours))
                 if self.parents[i] == blob and self.areas[i] >= self.config.min_hole_area_px]
        return sorted(holes, key=lambda i: -self.areas[i])

    def opening_contours(self, blob):
        holes = self.holes_of(blob)
        if len(holes) > 1 and self.areas[holes[1]] >= self.config.min_relative_area * self.areas[holes[0]]:
            raise OpeningNotFound('several_holes', f'{len(holes)} holes in the garment blob ({self.areas[holes[0]]:.0f}, '
                                                   f'{self.areas[holes[1]]:.0f} px...); expected one')
        hole = self.contours[holes[0]].reshape(-1, 2) if holes else None
        # Against the convex hull, a ring broken into a C counts as thin; its own outline would hug it.
        fill_ratio = self.areas[blob] / max(cv2.contourArea(cv2.convexHull(self.contours[blob])), 1.0)
        return OpeningContours(self.contours[blob].reshape(-1, 2), hole, fill_ratio)


@dataclass(frozen=True)
class DepthTrust:
    """Which depths to trust: ``reliable`` pixels (not on a depth discontinuity; None: all) and how
    contour depths are read (``config.DepthConfig``)."""
    reliable: np.ndarray = None
    config: DepthConfig = DepthConfig()


def visible_contour_points(depth, depth_mask, pixels, intrinsics, config, trust=DepthTrust()):
    """Back-project contour pixels with their depth: ((M,3) points, fraction of the pixels kept).
    Pixels without depth or on an occluded edge are dropped (the ordered resampling interpolates
    across the gaps)."""
    z = contour_depths(depth, depth_mask, pixels, config.depth_window_px, trust.reliable,
                       trust.config.window_radius_px, trust.config.tolerance_m)
    keep = np.isfinite(z)
    if config.occlusion_margin_m > 0:
        keep[keep] = ~occluded_edge(depth, depth_mask, pixels[keep], z[keep], config.occlusion_window_px,
                                    config.occlusion_margin_m)
    return back_project(pixels[keep, 0], pixels[keep, 1], z[keep], intrinsics), float(keep.mean())


def contour_points(depth, depth_mask, pixels, intrinsics, config, trust=DepthTrust()):
    """``visible_contour_points`` without the kept fraction."""
    return visible_contour_points(depth, depth_mask, pixels, intrinsics, config, trust)[0]


def filter_cloud(points, config):
    """Voxel downsampling, then statistical outlier removal (Open3D)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if config.voxel_size_m > 0:
        cloud = cloud.voxel_down_sample(config.voxel_size_m)
    if config.outlier_neighbors > 0 and len(cloud.points) > config.outlier_neighbors:
        cloud, _ = cloud.remove_statistical_outlier(config.outlier_neighbors, config.outlier_std_ratio)
    return np.asarray(cloud.points)


def nearest_index(reference, points):
    """Per point, the index of the nearest ``reference`` point (Open3D's nearest-neighbour search)."""
    search = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(np.ascontiguousarray(reference, np.float64)))
    search.knn_index()
    indices, _ = search.knn_search(o3d.core.Tensor(np.ascontiguousarray(points, np.float64)), 1)
    return indices.numpy()[:, 0]


def _require_points(points, config, what):
    if len(points) < config.min_points:
        raise OpeningNotFound('too_few_points', f'{len(points)} {what} points with valid depth after '
                                                f'filtering (need {config.min_points})')


def contour_cloud(depth, depth_mask, pixels, intrinsics, config, trust=DepthTrust()):
    """Contour pixels -> filtered, MLS-smoothed (M,3) cloud, unordered."""
    return smoothed_cloud(contour_points(depth, depth_mask, pixels, intrinsics, config, trust), config)


def smoothed_cloud(points, config):
    """Back-projected contour points (in contour order) -> continuity-checked, filtered, MLS-smoothed (M,3)
    cloud, in the contour's order again (each smoothed point takes the place of the contour point nearest to
    it: an opening folded or pulled out of shape is not star-shaped, so ordering it by angle would zig-zag)."""
    contour = points
    if len(points) >= config.min_points:
        contour = remove_ring_outliers(points, config, ordered=True)
        points = filter_cloud(contour, config)
    _require_points(points, config, 'opening contour')
    smoothed = mls_smooth(points, config.mls_radius_m, config.mls_order, config.mls_manifold)
    return smoothed[np.argsort(nearest_index(contour, smoothed), kind='stable')]


def trusted_band_points(depth, garment, intrinsics, trust=DepthTrust()):
    """The garment pixels whose depth agrees with the garment's own depths around them (the window mode
    of ``contour_depth.window_reference``: not a mixed pixel carrying what lies behind or beside the
    band), back-projected: (M,3) camera frame."""
    rows, cols = np.nonzero(garment & valid_depth_mask(depth))
    z = depth[rows, cols].astype(np.float64)
    if trust.config.window_radius_px > 0 and len(z):
        reference, _, _ = window_reference(depth, garment, np.column_stack([cols, rows]),
                                           trust.config.window_radius_px, trust.config.tolerance_m, trust.reliable)
        agrees = np.abs(z - reference) <= trust.config.tolerance_m
        rows, cols, z = rows[agrees], cols[agrees], z[agrees]
    return back_project(cols, rows, z, intrinsics)


def band_and_extra_points(depth, garment, intrinsics, trust, extra_points):
    """``trusted_band_points`` and ``extra_points`` ((K,3) in the same camera frame, or None) together."""
    points = trusted_band_points(depth, garment, intrinsics, trust)
    if extra_points is not None and len(extra_points):
        points = np.concatenate([points, np.asarray(extra_points, np.float64).reshape(-1, 3)])
    return points


def ring_centre_line(depth, garment, intrinsics, config, trust=DepthTrust(), extra_points=None):
    """``trusted_band_points`` (with ``extra_points``, (K,3) in the same camera frame: the band as other
    cameras see it) -> their per-sector medians around the ring (a band's centre line)."""
    points = band_and_extra_points(depth, garment, intrinsics, trust, extra_points)
    if len(points) >= config.min_points:
        points = remove_ring_outliers(filter_cloud(points, config), config)
    _require_points(points, config, 'ring')
    centre_line = angular_bin_medians(points, 4 * config.num_points)
    _require_points(centre_line, config, 'ring centre-line')
    return centre_line


TOUR_REPLACES = ('several_holes', 'too_few_points')   # refusals the band tour may replace


def extract_opening(depth, garment, intrinsics, config, previous=None, topology=None, anchors=None,
                    trust=DepthTrust(), extra_points=None):
    """Garment mask + depth -> ((N_o,3) ordered opening points, source); see ``_extract_opening``. The
    result has passed the continuity check (``continuity.check_ring``: isolated spikes repaired, else
    ``OpeningNotFound('discontinuous')``).

    With ``anchors`` (the grippers' positions) an opening that passes farther than
    ``config.max_grasp_gap_m`` from a gripper holding it, or a refusal in ``TOUR_REPLACES``, is checked
    against the band's tour (``band_tour_opening``): a twisted ring whose projection crosses itself shows one
    lobe's hole (or two holes) to the image's topology. The tour is taken where it passes nearer the grippers, and in place
    of a refusal only where it passes within ``max_grasp_gap_m`` of them."""
    failure = None
    try:
        opening, source = _extract_opening(depth, garment, intrinsics, config, previous, topology, anchors, trust,
                                           extra_points)
        opening = check_ring(opening, config)
    except OpeningNotFound as error:
        # What a twisted ring shows: two holes, or a hole whose edge is mostly hidden (too few points). A second
        # blob stays refused (on harsh striped frames its tour ran over the hand).
        if anchors is None or not config.max_grasp_gap_m or error.reason not in TOUR_REPLACES:
            raise
        opening, failure = None, error
    if anchors is None or not config.max_grasp_gap_m:
        return opening, source
    gap = np.inf if opening is None else gaps_to_curve(opening, anchors[1]).max()
    if gap > config.max_grasp_gap_m:
        try:
            toured = band_tour_opening(depth, garment, intrinsics, config, previous, anchors, trust, extra_points)
        except OpeningNotFound:
            toured = None
        toured_gap = np.inf if toured is None else gaps_to_curve(toured, anchors[1]).max()
        # Taken where it passes nearer the grippers; in place of a refusal only where it passes near them.
        if toured_gap < gap and (opening is not None or toured_gap <= config.max_grasp_gap_m):
            return toured, 'band_tour'
    if opening is None:
        raise failure
    return opening, source


def band_tour_opening(depth, garment, intrinsics, config, previous, anchors, trust, extra_points):
    """The ordered opening as the closed tour through the band's trusted points (``band_tour.py``), for a
    frame whose image topology gave no opening or none through the grippers (the ring's projection crossing
    itself). ``OpeningNotFound`` when the band has too few points."""
    points = band_and_extra_points(depth, garment, intrinsics, trust, extra_points)
    _require_points(points, config, 'band')
    tour = centre_line_tour(filter_cloud(points, config), config.tour_voxel_m, config.tour_radius_m)
    _require_points(tour, config, 'band tour')
    return check_ring(ordered_opening(tour, config.num_points, previous, anchors, in_order=True), config)


def _extract_opening(depth, garment, intrinsics, config, previous, topology, anchors, trust, extra_points):
    """Garment mask + depth -> ((N_o,3) ordered opening points, source 'inner' / 'ring_points' / 'outer').

    A hole whose contour keeps less than ``config.min_visible_hole_fraction`` of its pixels (the rest
    without depth or on the outline of something in front, e.g. the body seen through the opening, in
    front of its inner edge) gives the ``ring_points`` centre line instead: interpolating the inner
    contour across the body's outline cuts the opening short.

    ``topology`` (default: ``garment``) is the mask the contours are searched in, e.g. the garment plus
    the grippers holding it; depth is only ever read from ``garment`` pixels. ``previous`` is the last
    frame's ordered opening, which fixes start and direction; ``anchors`` (indices, positions) pins
    the grasped points' indices (see ``ordering.ordered_opening``). ``extra_points`` (K,3), this camera's
    frame: the band as other cameras see it, which the ring centre line also takes (a band hidden from this
    camera under the body's widest section, seen from beside the body). With ``config.contour == 'midline'`` the
    result is the mean of the ordered hole contour and the ordered outer contour (the middle of the
    cloth band, e.g. the sim's ground truth) instead of the hole contour alone.
    """
    contours = find_opening_contours(garment if topology is None else topology, config)
    count = config.num_points
    if contours.hole is None:
        if contours.broken_ring or contours.fill_ratio < config.ring_fill_ratio:
            ring = ring_centre_line(depth, garment, intrinsics, config, trust, extra_points)
            return ordered_opening(ring, count, previous, anchors), 'ring_points'
        return ordered_opening(contour_cloud(depth, garment, contours.outer, intrinsics, config, trust), count,
                               previous, anchors, in_order=True), 'outer'
    hole_points, visible = visible_contour_points(depth, garment, contours.hole, intrinsics, config, trust)
    if visible < config.min_visible_hole_fraction:   # the hole's edge is mostly the outline of the body in front
        ring = ring_centre_line(depth, garment, intrinsics, config, trust, extra_points)
        return ordered_opening(ring, count, previous, anchors), 'ring_points'
    inner = ordered_opening(smoothed_cloud(hole_points, config), count, previous, anchors, in_order=True)
    if config.contour == 'inner':
        return inner, 'inner'
    outer = ordered_opening(contour_cloud(depth, garment, contours.outer, intrinsics, config, trust), count, inner,
                            anchors, in_order=True)
    return (inner + outer) / 2, 'inner'
