"""Body cloud from a depth frame captured before the task starts (Sec. VII-B of the paper).

The body is segmented by depth (``segmentation.body_mask``: the nearest cluster of depths, so not the
floor behind it; garment and gripper pixels and their fringe excluded, then
bridged by a closing where they cross the silhouette); the outer contour of its silhouette, with depths
read from the body's own trusted pixels (``contour_depth.py``: not the mixed pixels on the silhouette), is
back-projected and
extended along the camera's z axis by ``depth_extent_m`` (the unseen far side is assumed to continue
straight away from the camera, e.g. a head seen from above or a hand seen from the front), then
downsampled to N_b points of roughly uniform density by farthest-point sampling (Open3D).
Points are in the camera optical frame; ``geometry.transform_points(points, base_T_camera)`` moves
them to a base frame.
"""
import cv2
import numpy as np
import open3d as o3d

from .config import DepthConfig
from .errors import BodyNotFound, BodyViewConflict
from .body_views import carved, image_pixels, seen_empty
from .geometry import back_project
from .inputs import valid_depth_mask
from .contour_depth import contour_depths, occluded_edge
from .segmentation import body_mask, depth_discontinuities, depth_range_mask, dilated


def silhouette_contour_pixels(mask, min_area_px):
    """(K,2) pixels (u, v) on the outer contour of the body mask's largest region."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise BodyNotFound('no body pixels in the configured depth range')
    largest = max(contours, key=cv2.contourArea)
    if cv2.contourArea(largest) < min_area_px:
        raise BodyNotFound(f'body region of {cv2.contourArea(largest):.0f} px is below {min_area_px} px')
    return largest.reshape(-1, 2)


def extend_along_camera_axis(points, depth_extent, layer_spacing):
    """Copies of (K,3) points shifted by 0, s, 2s, ... up to ``depth_extent`` along +z (away from the
    camera) -> (K * layers, 3)."""
    if depth_extent <= 0:
        return points.copy()
    layers = max(1, int(np.ceil(depth_extent / layer_spacing)) + 1)
    shifts = np.linspace(0.0, depth_extent, layers)
    extended = np.repeat(points[None], layers, axis=0)
    extended[:, :, 2] += shifts[:, None]
    return extended.reshape(-1, 3)


def uniform_downsample(points, count):
    """``count`` points of roughly uniform density: farthest-point sampling (Open3D), deterministic."""
    if len(points) < count:
        raise BodyNotFound(f'only {len(points)} body points, need {count}')
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    return np.asarray(cloud.farthest_point_down_sample(count).points)


def clearance_margin(points, config):
    """How much nearer than its nearest point (m) the body's surface may be to something: ``sample_gap`` (a
    point between samples) plus ``config.clearance_margin_m`` (the perceived surface's own error). A planner
    that adds both to its clearance keeps it from the surface; one that composes the gap at right angles
    (control/guard.py SafetyLimits.with_extra_clearance) keeps it too, with less room lost."""
    return sample_gap(points) + float(config.clearance_margin_m)


def sample_gap(points):
    """How far along the surface a point of it may lie from the cloud's nearest sample (m): half the cloud's
    median nearest-neighbour spacing; 0 for fewer than two points."""
    points = np.asarray(points, np.float64)
    if len(points) < 2:
        return 0.0
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    return float(0.5 * np.median(np.asarray(cloud.compute_nearest_neighbor_distance())))


def median_spacing(points):
    """Median distance between consecutive points of an ordered contour."""
    return float(np.median(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def fill_along_contour(z):
    """NaN depths of a closed contour interpolated from the valid ones either side (cyclically)."""
    valid = np.isfinite(z)
    if valid.all() or valid.sum() < 2:
        return z
    index = np.arange(len(z))
    known = index[valid]
    period = len(z)
    extended = np.concatenate([known - period, known, known + period])
    values = np.tile(z[valid], 3)
    return np.where(valid, z, np.interp(index, extended, values))


def extract_body(depth, intrinsics, config, exclude=None, depth_config=None, views=()):
    """Depth frame (before the task) -> (N_b,3) body points in the camera frame. ``exclude``: pixels
    known not to be body (the garment, the grippers; their fringe of ``config.exclude_margin_px`` gives
    no depth either); ``depth_config``: config.DepthConfig (discontinuity
    and contour-depth settings; default: its defaults); ``views``: body_views.BodyView of cameras beside
    the body, which carve the cloud and add the surface they see."""
    cloud, surface, silhouette = dense_body_cloud(depth, intrinsics, config, exclude, depth_config or DepthConfig())
    if views:
        check_views_agree(surface, views, config)
        # What the side cameras add is kept to the part of the body this camera's cloud stands for: inside its
        # silhouette and no deeper than the extended contour (not the shoulders below a head, say).
        bound, deepest = dilated(silhouette, config.carve_edge_px), cloud[:, 2].max()
        cloud = carved(cloud, views, config.carve_tolerance_m,
                       region=lambda points: in_silhouette(points, bound, intrinsics, deepest))
    return uniform_downsample(cloud, config.num_points)


def in_silhouette(points, silhouette, intrinsics, max_depth):
    """(N,) bool: the camera-frame points that project into ``silhouette`` no deeper than ``max_depth``."""
    inside = np.zeros(len(points), bool)
    index, (u, v) = image_pixels(points, intrinsics, silhouette.shape, max_depth)
    inside[index] = silhouette[v, u]
    return inside


def check_views_agree(surface, views, config):
    """BodyViewConflict when a camera beside the body would see through more than
    ``config.carve_max_conflict`` of the surface this camera measured: its pose (or its moment) is not the
    one given, and carving with it would cut real body away."""
    for index, view in enumerate(views):
        share = float(seen_empty(surface, view, config.carve_tolerance_m).mean()) if len(surface) else 0.0
        if share > config.carve_max_conflict:
            raise BodyViewConflict(index, share)


def dense_body_cloud(depth, intrinsics, config, exclude, depth_config):
    """The extended silhouette contour (and the seen surface, if configured) before downsampling, the
    surface this camera measured (back-projected body pixels off depth discontinuities) and the body's mask."""
    edges = depth_discontinuities(depth, depth_config.jump_m, depth_config.jump_ratio)
    mask = body_mask(depth, config.depth_range_m, exclude=None if exclude is None else dilated(exclude, 1),
                     closing_px=config.closing_px, edges=edges,
                     min_area_px=config.min_area_px, gate_margin_m=config.gate_margin_m,
                     gate_gap_m=config.gate_gap_m, hidden_bridge_px=config.hidden_bridge_px)
    # Depth only from pixels measured on the body, not from what the closings filled in, nor from the
    # garment's anti-aliased fringe (its mixed colour no longer matches the garment's).
    measured = mask & depth_range_mask(depth, config.depth_range_m)
    if exclude is not None:
        measured &= ~dilated(exclude, config.exclude_margin_px)
    pixels = silhouette_contour_pixels(mask, config.min_area_px)
    z = contour_depths(depth, measured, pixels, config.depth_window_px, ~edges, depth_config.window_radius_px,
                       depth_config.tolerance_m, replace=False)
    z = fill_along_contour(z)        # mixed pixels, and under the garment: the depths either side, interpolated
    keep = np.isfinite(z)
    # Where the contour runs along the edge of something in front of the body (the garment lying on it, not
    # bridged above), it is an occlusion, not the body's silhouette: the body goes on under it, so the point
    # is kept where it is seen but not extended away from the camera (that would be inside the body).
    extend = ~occluded_edge(depth, mask, pixels[keep], z[keep], 2, 2 * depth_config.tolerance_m)
    contour = back_project(pixels[keep, 0], pixels[keep, 1], z[keep], intrinsics)
    if len(contour) < 3:
        raise BodyNotFound(f'only {len(contour)} body contour pixels with valid depth')
    spacing = max(median_spacing(contour), 1e-4)
    # Layers as dense as the contour, and enough of them to leave farthest-point sampling a choice.
    if config.depth_extent_m > 0:
        spacing = min(spacing, config.depth_extent_m / max(1, 2 * config.num_points // len(contour)))
    cloud = np.vstack([extend_along_camera_axis(contour[extend], config.depth_extent_m, spacing), contour[~extend]])
    rows, cols = np.nonzero(measured & ~edges)
    surface = back_project(cols, rows, depth[rows, cols], intrinsics)
    if config.include_visible_surface:
        cloud = np.vstack([cloud, surface])
    return cloud, surface, mask
