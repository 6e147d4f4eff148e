"""Opening extraction: garment mask -> inner contour -> 3-D points -> filtered, smoothed cloud.

Contour choice (OpenCV ``findContours`` with the two-level ``RETR_CCOMP`` hierarchy):

* The garment must be one blob: blobs smaller than ``min_contour_area_px`` are noise; if another blob
  is at least ``min_relative_area`` of the largest, the frame is ambiguous -> ``OpeningNotFound
  ('several_contours')``; no blob at all -> ``OpeningNotFound('no_contour')``.
* The opening is the hole of that blob (its inner contour). Two comparable holes (e.g. a ring
  twisted into a figure eight) -> ``OpeningNotFound('several_holes')``.
* No hole (the ring seen edge-on, or the hole hidden behind the cloth): fall back to the blob's outer
  contour, which then traces the visible rim of the whole ring; the result says ``source='outer'``
  so callers can weigh it. Its points are still ordered by angle in their best-fit plane.

With ``contour: midline`` the hole's and the outer contour's ordered points are averaged, which gives the
middle of the cloth band instead of its inner edge.

Contour pixels take the median depth of the garment pixels in a small window around them (robust to a
dropped or flying depth pixel at the cloth's edge), are back-projected, voxel-downsampled, cleaned by
Open3D's statistical outlier removal and smoothed by MLS (see ``mls.py``).
"""
from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d

from .errors import OpeningNotFound
from .geometry import back_project
from .inputs import valid_depth_mask
from .mls import mls_smooth
from .ordering import ordered_opening


@dataclass(frozen=True)
class OpeningContours:
    outer: np.ndarray    # (K,2) int (u=column, v=row) pixels of the garment blob's outer contour
    hole: np.ndarray     # (K,2) pixels of the hole's contour, or None when no hole is visible

    @property
    def source(self):
        return 'outer' if self.hole is None else 'inner'


def find_opening_contours(mask, config):
    """The garment blob's outer contour and its hole in a boolean mask (see the module docstring)."""
    if not mask.any():
        raise OpeningNotFound('no_garment_pixels', 'no pixel of the garment colour in its depth range')
    contours, hierarchy = cv2.findContours(mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    links = hierarchy[0]  # per contour: next, previous, first child, parent
    areas = np.array([cv2.contourArea(contour) for contour in contours])
    outer = [i for i in range(len(contours)) if links[i][3] < 0 and areas[i] >= config.min_contour_area_px]
    if not outer:
        raise OpeningNotFound('no_contour', f'no garment blob of at least {config.min_contour_area_px} px '
                                            f'(largest {areas.max():.0f} px)')
    outer.sort(key=lambda i: -areas[i])
    rivals = [i for i in outer[1:] if areas[i] >= config.min_relative_area * areas[outer[0]]]
    if rivals:
        sizes = ', '.join(f'{areas[i]:.0f}' for i in [outer[0]] + rivals)
        raise OpeningNotFound('several_contours', f'{1 + len(rivals)} garment blobs of comparable area '
                                                  f'({sizes} px); expected one')
    blob = outer[0]
    holes = [i for i in range(len(contours)) if links[i][3] == blob and areas[i] >= config.min_hole_area_px]
    holes.sort(key=lambda i: -areas[i])
    if len(holes) > 1 and areas[holes[1]] >= config.min_relative_area * areas[holes[0]]:
        raise OpeningNotFound('several_holes', f'{len(holes)} holes in the garment blob '
                                               f'({areas[holes[0]]:.0f}, {areas[holes[1]]:.0f} px...); expected one')
    hole = contours[holes[0]].reshape(-1, 2) if holes else None
    return OpeningContours(contours[blob].reshape(-1, 2), hole)


def window_median_depth(depth, mask, pixels, half_width):
    """Median of valid, masked depth in a (2w+1)^2 window around each pixel; NaN where none."""
    height, width = depth.shape
    offsets = np.arange(-half_width, half_width + 1)
    du, dv = np.meshgrid(offsets, offsets)
    u = np.clip(pixels[:, 0:1] + du.ravel(), 0, width - 1)
    v = np.clip(pixels[:, 1:2] + dv.ravel(), 0, height - 1)
    samples = depth[v, u].astype(np.float64)
    usable = mask[v, u] & valid_depth_mask(samples)
    samples[~usable] = np.nan
    result = np.full(len(pixels), np.nan)
    has_any = usable.any(axis=1)
    result[has_any] = np.nanmedian(samples[has_any], axis=1)
    return result


def contour_points(depth, depth_mask, pixels, intrinsics, depth_window_px):
    """Back-project contour pixels with their (window-median) depth; pixels without depth are dropped."""
    z = window_median_depth(depth, depth_mask, pixels, depth_window_px)
    keep = np.isfinite(z)
    return back_project(pixels[keep, 0], pixels[keep, 1], z[keep], intrinsics)


def filter_cloud(points, config):
    """Voxel downsampling, then statistical outlier removal (Open3D)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if config.voxel_size_m > 0:
        cloud = cloud.voxel_down_sample(config.voxel_size_m)
    if config.outlier_neighbors > 0 and len(cloud.points) > config.outlier_neighbors:
        cloud, _ = cloud.remove_statistical_outlier(config.outlier_neighbors, config.outlier_std_ratio)
    return np.asarray(cloud.points)


def contour_cloud(depth, depth_mask, pixels, intrinsics, config):
    """Contour pixels -> filtered, MLS-smoothed (M,3) cloud, unordered."""
    points = contour_points(depth, depth_mask, pixels, intrinsics, config.depth_window_px)
    if len(points) >= config.min_points:
        points = filter_cloud(points, config)
    if len(points) < config.min_points:
        raise OpeningNotFound('too_few_points', f'{len(points)} opening points with valid depth after '
                                                f'filtering (need {config.min_points})')
    return mls_smooth(points, config.mls_radius_m, config.mls_order, config.mls_manifold,
                      config.mls_max_neighbors)


def extract_opening(depth, garment, intrinsics, config, previous=None, topology=None):
    """Garment mask + depth -> ((N_o,3) ordered opening points, contour source 'inner' / 'outer').

    ``topology`` (default: ``garment``) is the mask the contours are searched in, e.g. the garment plus
    the grippers holding it; depth is only ever read from ``garment`` pixels. ``previous`` is the last
    frame's ordered opening, which fixes start and direction. With ``config.contour == 'midline'`` the
    result is the mean of the ordered hole contour and the ordered outer contour (the middle of the
    cloth band, e.g. the sim's ground truth) instead of the hole contour alone.
    """
    contours = find_opening_contours(garment if topology is None else topology, config)
    if contours.hole is None or config.contour == 'inner':
        pixels = contours.outer if contours.hole is None else contours.hole
        cloud = contour_cloud(depth, garment, pixels, intrinsics, config)
        return ordered_opening(cloud, config.num_points, previous), contours.source
    inner = ordered_opening(contour_cloud(depth, garment, contours.hole, intrinsics, config),
                            config.num_points, previous)
    outer = ordered_opening(contour_cloud(depth, garment, contours.outer, intrinsics, config),
                            config.num_points, inner)
    return (inner + outer) / 2, contours.source
