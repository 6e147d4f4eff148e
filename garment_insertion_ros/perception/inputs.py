"""Validation of one RGB-D frame before any processing, so malformed input fails with a clear
:class:`InputError` instead of a numpy/OpenCV error deep inside the pipeline."""
import numpy as np

from .errors import InputError
from .geometry import Intrinsics


def valid_depth_mask(depth):
    """Pixels with a usable measurement: finite and > 0 (0 and NaN mean "no return" on depth sensors)."""
    with np.errstate(invalid='ignore'):
        return np.isfinite(depth) & (depth > 0)


def validate_depth(depth):
    if not isinstance(depth, np.ndarray):
        raise InputError(f'depth must be a numpy array, got {type(depth).__name__}')
    if depth.ndim != 2:
        raise InputError(f'depth must be (H, W), got shape {depth.shape}')
    if depth.dtype not in (np.float32, np.float64):
        raise InputError(f'depth must be float32/float64 metres, got dtype {depth.dtype} '
                         '(convert 16UC1 millimetres before calling the perception core)')
    if not valid_depth_mask(depth).any():
        raise InputError('depth has no valid pixel (all NaN, inf or <= 0)')


def validate_frame(rgb, depth, intrinsics):
    """Check dtypes, shapes and size agreement of colour, depth and intrinsics; return Intrinsics."""
    intrinsics = Intrinsics.from_any(intrinsics)
    if not isinstance(rgb, np.ndarray):
        raise InputError(f'rgb must be a numpy array, got {type(rgb).__name__}')
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f'rgb must be (H, W, 3), got shape {rgb.shape}')
    if rgb.dtype != np.uint8:
        raise InputError(f'rgb must be uint8, got dtype {rgb.dtype}')
    validate_depth(depth)
    if rgb.shape[:2] != depth.shape:
        raise InputError(f'colour {rgb.shape[1]}x{rgb.shape[0]} and depth {depth.shape[1]}x{depth.shape[0]} '
                         'sizes differ (depth must be aligned to colour)')
    if (intrinsics.height, intrinsics.width) != depth.shape:
        raise InputError(f'intrinsics are for {intrinsics.width}x{intrinsics.height} but the images are '
                         f'{depth.shape[1]}x{depth.shape[0]}')
    return intrinsics
