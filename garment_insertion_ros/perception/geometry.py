"""Pinhole camera model and small point-cloud geometry helpers (camera optical frame: x right, y down,
z forward, metres; depth images hold the z coordinate, not the ray length)."""
from dataclasses import dataclass, replace

import cv2
import numpy as np

from .errors import InputError

# CameraInfo distortion models (sensor_msgs/distortion_models.h) that back_project and project follow.
DISTORTION_MODELS = ('plumb_bob', 'rational_polynomial', 'equidistant')
# OpenCV's default of 5 iterations leaves pixels at a wide lens' edge off; 50 converge to 1e-10.
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, the one type for the perception core and the ROS conversions
    (``ros/camera_info.py``); ``distortion`` is the D vector of ``distortion_model`` as in a CameraInfo:
    ``plumb_bob`` / ``rational_polynomial`` (OpenCV's radial-tangential model) or ``equidistant``
    (fisheye). A camera driver's unrectified colour image, with the depth registered to it, carries its D:
    ``back_project`` and ``project`` then undo and apply the distortion (all zeros: a rectified image)."""
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    distortion: tuple = ()
    distortion_model: str = 'plumb_bob'

    def __post_init__(self):
        if self.distorted and self.distortion_model not in DISTORTION_MODELS:
            raise InputError(f'distortion model {self.distortion_model!r} with D = {list(self.distortion)} is '
                             f'not supported (one of {", ".join(DISTORTION_MODELS)}); rectify the images first '
                             f'(image_proc) and give the rectified CameraInfo')
        counts = (4,) if self.distortion_model == 'equidistant' else (4, 5, 8, 12, 14)   # OpenCV's
        if self.distorted and len(self.distortion) not in counts:
            raise InputError(f'{self.distortion_model} distortion takes {" or ".join(map(str, counts))} '
                             f'coefficients, got D = {list(self.distortion)}')

    @property
    def distorted(self):
        """True when D has a non-zero coefficient (the image is not rectified)."""
        return any(float(d) != 0.0 for d in self.distortion)

    def matrix(self):
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_any(cls, value):
        """Accept an Intrinsics, a sequence (fx, fy, cx, cy, width, height) like the sim's CameraFrame,
        a mapping with those keys, or any object with those attributes."""
        if isinstance(value, cls):
            return value
        names = ('fx', 'fy', 'cx', 'cy', 'width', 'height')
        try:
            if isinstance(value, dict):
                fields = [value[name] for name in names]
            elif all(hasattr(value, name) for name in names):
                fields = [getattr(value, name) for name in names]
            else:
                fields = list(value)
                if len(fields) != 6:
                    raise InputError(f'intrinsics need 6 values (fx, fy, cx, cy, width, height), got {len(fields)}')
            fx, fy, cx, cy = (float(f) for f in fields[:4])
            width, height = int(fields[4]), int(fields[5])
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f'unreadable intrinsics {value!r}: {exc}') from exc
        if not all(np.isfinite([fx, fy, cx, cy])) or fx <= 0 or fy <= 0:
            raise InputError(f'intrinsics must be finite with fx, fy > 0, got fx={fx} fy={fy} cx={cx} cy={cy}')
        if width <= 0 or height <= 0:
            raise InputError(f'image size must be positive, got {width}x{height}')
        return cls(fx, fy, cx, cy, width, height)


def cropped(intrinsics, left, top, width, height):
    """Intrinsics of the image window starting at column ``left``, row ``top``: same rays, principal
    point shifted, so back-projecting window pixels gives the same points as the full image."""
    return replace(intrinsics, cx=intrinsics.cx - left, cy=intrinsics.cy - top, width=width, height=height)


def back_project(u, v, z, intrinsics):
    """Pixels (column u, row v, OpenCV convention: integer index = pixel centre) at depth z -> (N,3); the
    pixels of a distorted image are undistorted first (the depth is z along the undistorted ray)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if intrinsics.distorted and u.size:
        x, y = _undistorted_normalised(u, v, intrinsics)
        return np.stack([x * z, y * z, z], axis=-1)
    x = (u - intrinsics.cx) * z / intrinsics.fx
    y = (v - intrinsics.cy) * z / intrinsics.fy
    return np.stack([x, y, z], axis=-1)


def project(points, intrinsics):
    """(N,3) camera-frame points -> (N,2) pixel coordinates (u, v), distorted as the camera's image is."""
    points = np.asarray(points, dtype=np.float64)
    if intrinsics.distorted and len(points):
        return _distorted_pixels(points, intrinsics)
    u = points[:, 0] * intrinsics.fx / points[:, 2] + intrinsics.cx
    v = points[:, 1] * intrinsics.fy / points[:, 2] + intrinsics.cy
    return np.stack([u, v], axis=-1)


def _undistorted_normalised(u, v, intrinsics):
    """Distorted pixels -> undistorted normalised image coordinates (x, y) = (X/Z, Y/Z), by OpenCV's
    iterative inversion."""
    shape = u.shape
    pixels = np.stack([u.ravel(), v.ravel()], axis=-1).reshape(-1, 1, 2)
    matrix, coefficients = intrinsics.matrix(), np.asarray(intrinsics.distortion, np.float64)
    if intrinsics.distortion_model == 'equidistant':
        normalised = cv2.fisheye.undistortPoints(pixels, matrix, coefficients, criteria=UNDISTORT_CRITERIA)
    else:
        normalised = cv2.undistortPointsIter(pixels, matrix, coefficients, None, None, UNDISTORT_CRITERIA)
    normalised = normalised.reshape(-1, 2)
    return normalised[:, 0].reshape(shape), normalised[:, 1].reshape(shape)


def _distorted_pixels(points, intrinsics):
    """Camera-frame points -> pixels of the distorted image."""
    objects = points.reshape(-1, 1, 3)
    zero = np.zeros(3)
    matrix, coefficients = intrinsics.matrix(), np.asarray(intrinsics.distortion, np.float64)
    if intrinsics.distortion_model == 'equidistant':
        pixels, _ = cv2.fisheye.projectPoints(objects, zero, zero, matrix, coefficients)
    else:
        pixels, _ = cv2.projectPoints(objects, zero, zero, matrix, coefficients)
    return pixels.reshape(-1, 2)


def transform_points(points, target_T_source):
    """Apply a 4x4 homogeneous transform to (N,3) points (e.g. base_T_camera to go camera -> base)."""
    transform = np.asarray(target_T_source, dtype=np.float64)
    if transform.shape != (4, 4) or not np.all(np.isfinite(transform)):
        raise InputError(f'transform must be a finite 4x4 matrix, got shape {transform.shape}')
    points = np.asarray(points, dtype=np.float64)
    return points @ transform[:3, :3].T + transform[:3, 3]


def fit_plane(points):
    """Least-squares plane through (N,3) points -> (centroid (3,), unit normal (3,), in-plane axes (2,3)).

    The normal is the direction of least spread; its sign is arbitrary (callers orient it)."""
    centroid = points.mean(axis=0)
    _, _, rows = np.linalg.svd(points - centroid, full_matrices=False)
    return centroid, rows[2], rows[:2]
