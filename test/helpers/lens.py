"""Frames as a camera with lens distortion would give them, made from pinhole renders."""
import cv2
import numpy as np

from garment_insertion_ros.perception.geometry import UNDISTORT_CRITERIA

WIDE_LENS = (-0.28, 0.08, 0.0005, -0.0004, 0.0)   # plumb_bob k1 k2 p1 p2 k3 of a wide-angle colour camera


def through_lens(image, pinhole, distortion, interpolation):
    """The image a camera with this lens (plumb_bob ``distortion``, the intrinsics ``pinhole``) would give of
    the scene in the pinhole ``image``: each distorted pixel takes the pinhole image at its undistorted place."""
    height, width = image.shape[:2]
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    source = cv2.undistortPointsIter(np.stack([u.ravel(), v.ravel()], -1).reshape(-1, 1, 2), pinhole.matrix(),
                                     np.asarray(distortion), None, pinhole.matrix(), UNDISTORT_CRITERIA)
    source = source.reshape(height, width, 2).astype(np.float32)
    return cv2.remap(image, source[..., 0], source[..., 1], interpolation, borderMode=cv2.BORDER_CONSTANT)
