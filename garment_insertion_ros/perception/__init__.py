"""Perception core (paper Sec. VII-B): RGB-D frame -> ordered garment-opening points and body points.

Pure numpy / OpenCV / Open3D, no rclpy; the perception node wraps :class:`PerceptionPipeline`::

    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())        # config/perception.yaml
    pipeline.calibrate_garment(rgb, depth, intrinsics, grippers)       # optional: learn the garment's colours
    body = pipeline.capture_body(rgb, depth, intrinsics)                # once, before the task (N_b, 3)
    result = pipeline.process(rgb, depth, intrinsics,                   # every frame
                              anchors=(gripper_indices, gripper_positions_in_camera_frame))  # optional
    result.opening (N_o, 3), result.source, result.timings_ms
    transform_points(result.opening, base_T_camera)                     # camera -> base frame

Inputs: rgb (H, W, 3) uint8, depth (H, W) float32/64 metres aligned to colour (0 / NaN = no return),
intrinsics (fx, fy, cx, cy, width, height) like the sim's CameraFrame. Outputs are in the camera optical
frame (x right, y down, z forward), metres.

``result.source`` says how the opening was found: ``inner`` (the hole's contour; the default
``contour: midline`` averages it with the outer contour), ``ring_points`` (no hole visible but a thin
or broken ring: its pixels averaged per angular sector), ``outer`` (a filled blob: its outline),
``band_tour`` (with the grippers known: the image gave two holes, a hole with too few points, or an opening
passing more than ``opening.max_grasp_gap_m`` from a gripper holding it, as a twisted ring whose projection
crosses itself does; the closed tour through the band's 3-D points, ``band_tour``).

Made for what a real RGB-D camera delivers: mixed ("flying") depth pixels at depth discontinuities,
noise, dropout, a floor behind, skin-toned bodies, garments of any colour. The garment's depth is gated
per frame from the grippers' positions and the body (``depth_gate``), contour depths come from the
object's own trusted pixels (``contour_depth``), the ring is checked for continuity (``continuity``), the
body is the nearest depth cluster (``segmentation.body_mask``), and the garment's colours can be learned
from one frame (``calibration``).

Failures are :class:`PerceptionError` subclasses, one per frame, meant to become a rate-limited error:
:class:`InputError` (also a ValueError: dtype, shape, colour/depth/intrinsics size mismatch, no valid
depth pixel, bad anchors or config), :class:`OpeningNotFound` with ``reason`` in ``no_garment_pixels``,
``no_contour``, ``several_contours``, ``several_holes``, ``too_few_points``, ``discontinuous``,
:class:`BodyNotFound`, :class:`BodyViewConflict` (a camera beside the body disagrees with the scene camera) and
``calibration.CalibrationError``. A failed frame leaves the
ordering state as it was.

Modules: ``segmentation`` (masks), ``depth_gate``, ``opening`` (contours -> cloud), ``contour_depth``,
``continuity``, ``band_tour`` (a ring's centre line from its 3-D points), ``mls`` (smoothing), ``ordering``
(N_o ordered points over time), ``body``, ``body_views`` (the body carved by cameras beside it),
``calibration``, ``geometry`` (pinhole, transforms), ``inputs`` (validation), ``config``, ``pipeline``;
test and bench frames: ``synthetic`` (analytic shapes), ``sim_frames`` (the simulator's scenes),
``sensor`` (camera artefacts), ``appearance`` (looks); benches: ``bench``, ``accuracy``,
``pcl_reference`` (bench only).
"""
from .config import PerceptionConfig
from .errors import BodyNotFound, BodyViewConflict, InputError, OpeningNotFound, PerceptionError
from .geometry import Intrinsics, transform_points

_PIPELINE_NAMES = ('OpeningTracker', 'PerceptionPipeline', 'PerceptionResult')


def __getattr__(name):
    """The pipeline (and Open3D with it, 1-2 s to import) loads on first use, so modules that only need
    the light parts (e.g. ``geometry.Intrinsics`` in the fake robot's camera conversions) stay light."""
    if name in _PIPELINE_NAMES:
        from . import pipeline
        return getattr(pipeline, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')

__all__ = ['PerceptionConfig', 'PerceptionPipeline', 'PerceptionResult', 'OpeningTracker', 'Intrinsics',
           'transform_points', 'PerceptionError', 'InputError', 'OpeningNotFound', 'BodyNotFound', 'BodyViewConflict']
