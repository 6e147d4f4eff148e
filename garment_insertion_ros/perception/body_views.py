"""The body seen by cameras beside it as well: the scene camera's extruded silhouette carved by their depth.

The scene camera alone sees the body's outline and assumes the unseen far side goes on straight away from
it (``body.py``); below a head's widest section, seen from above, that cylinder is wider than the face and
the neck, and a planner keeping its clearance from it keeps the garment off where it has to go. A camera
beside the body measures that side. Each such view drops every point of the cloud that it saw to be empty
space (the point lies in front of the depth it measured along the point's ray) and adds the body surface it
measured. A point is judged against the nearest depth measured within ``carve_edge_px`` of its pixel, not
the pixel's own: at a depth discontinuity a camera returns mixed depths anywhere between the near surface and
the far one, and a point just off the silhouette of the near one must not be judged by the far one. A pixel
that cannot judge a point keeps it: outside the image, no depth return (dark hair gives none) or the
garment's or the grippers' colours. So carving only removes what a camera saw through.

Plain numpy / OpenCV; every cloud in the scene camera's optical frame, metres.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import Intrinsics, back_project, project, transform_points
from .inputs import valid_depth_mask
from .segmentation import body_mask, depth_discontinuities, depth_range_mask, dilated


@dataclass(frozen=True)
class BodyView:
    """One frame of a camera beside the body, of the body alone, and where that camera is."""
    nearest: np.ndarray          # (H, W) metres: the nearest depth measured within carve_edge_px; inf: none
    intrinsics: Intrinsics
    unknown: np.ndarray          # (H, W) bool: pixels that judge no point (see the module docstring)
    camera_T_view: np.ndarray    # (4, 4): this camera's optical frame -> the scene camera's
    surface: np.ndarray          # (M, 3) the body surface it measured, in the scene camera's frame


def body_view(depth, intrinsics, camera_T_view, config, depth_config, exclude=None):
    """A BodyView of ``depth`` (the body alone, as a camera beside it sees it). ``exclude``: the garment's
    and grippers' pixels (their fringe of ``config.exclude_margin_px`` judges nothing either); ``config``:
    config.BodyConfig; ``depth_config``: config.DepthConfig."""
    intrinsics = Intrinsics.from_any(intrinsics)
    camera_T_view = np.asarray(camera_T_view, np.float64)
    edges = depth_discontinuities(depth, depth_config.jump_m, depth_config.jump_ratio)
    unknown = ~valid_depth_mask(depth)
    if exclude is not None:
        unknown |= dilated(exclude, config.exclude_margin_px)
    measured = np.where(unknown, np.inf, depth).astype(np.float32)
    size = 2 * config.carve_edge_px + 1
    nearest = cv2.erode(measured, np.ones((size, size), np.uint8), borderType=cv2.BORDER_REPLICATE)
    mask = body_mask(depth, config.depth_range_m, exclude=exclude, closing_px=config.closing_px, edges=edges,
                     min_area_px=config.min_area_px, gate_margin_m=config.gate_margin_m,
                     gate_gap_m=config.gate_gap_m)
    rows, cols = np.nonzero(mask & depth_range_mask(depth, config.depth_range_m) & ~unknown & ~edges)
    surface = transform_points(back_project(cols, rows, depth[rows, cols], intrinsics), camera_T_view)
    return BodyView(nearest, intrinsics, unknown, camera_T_view, surface)


def image_pixels(points, intrinsics, shape, max_depth=np.inf):
    """(index (K,) of the camera-frame ``points`` in front of the camera, no deeper than ``max_depth``, that
    fall in an image of ``shape``; their pixels' (u (K,), v (K,)))."""
    points = np.asarray(points, np.float64)
    ahead = np.flatnonzero((points[:, 2] > 1e-6) & (points[:, 2] <= max_depth))
    if not len(ahead):
        return ahead, (ahead, ahead)
    pixels = np.rint(project(points[ahead], intrinsics)).astype(np.int64)
    height, width = shape
    inside = (pixels[:, 0] >= 0) & (pixels[:, 0] < width) & (pixels[:, 1] >= 0) & (pixels[:, 1] < height)
    return ahead[inside], (pixels[inside, 0], pixels[inside, 1])


def seen_empty(points, view, tolerance_m):
    """(N,) bool: ``view`` measured every depth about the point's ray more than ``tolerance_m`` beyond it."""
    local = transform_points(points, np.linalg.inv(view.camera_T_view))
    empty = np.zeros(len(local), bool)
    index, (u, v) = image_pixels(local, view.intrinsics, view.nearest.shape)
    judged = ~view.unknown[v, u]
    empty[index[judged]] = local[index[judged], 2] < view.nearest[v[judged], u[judged]] - tolerance_m
    return empty


def carved(points, views, tolerance_m, region=None):
    """``points`` with every view's measured surface added (where ``region(points) -> (N,) bool`` allows it)
    and what any view saw through dropped."""
    added = [view.surface if region is None else view.surface[region(view.surface)] for view in views]
    cloud = np.vstack([np.asarray(points, np.float64).reshape(-1, 3)] + added)
    keep = np.ones(len(cloud), bool)
    for view in views:
        keep &= ~seen_empty(cloud, view, tolerance_m)
    return cloud[keep]
