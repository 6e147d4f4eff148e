"""sensor_msgs/CameraInfo <-> pinhole intrinsics (``Intrinsics`` is the perception core's, re-exported here)."""
import numpy as np
from sensor_msgs.msg import CameraInfo

from garment_insertion_ros.perception.geometry import Intrinsics
from garment_insertion_ros.ros.header import make_header

__all__ = ['Intrinsics', 'camera_info_to_intrinsics', 'intrinsics_to_camera_info']


def intrinsics_to_camera_info(intrinsics, frame_id='', stamp=None):
    """A CameraInfo for a single pinhole camera (R = I, P = [K | 0]), with the intrinsics' distortion as D."""
    fx, fy, cx, cy = (float(v) for v in (intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy))
    return CameraInfo(
        header=make_header(frame_id, stamp), width=int(intrinsics.width), height=int(intrinsics.height),
        distortion_model=intrinsics.distortion_model, d=[float(v) for v in intrinsics.distortion],
        k=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])


def camera_info_to_intrinsics(msg):
    """Intrinsics from CameraInfo.k; raises ValueError for an uncalibrated (all-zero K) message."""
    k = np.asarray(msg.k, dtype=float)
    if k[0] <= 0 or k[4] <= 0 or k[8] == 0:
        raise ValueError(f'CameraInfo K = {k.tolist()} is not a calibrated camera matrix: expected '
                         f'fx = K[0] > 0, fy = K[4] > 0 and K[8] = 1')
    if msg.width <= 0 or msg.height <= 0:
        raise ValueError(f'CameraInfo has size {msg.width}x{msg.height}, expected positive width and height')
    return Intrinsics(fx=k[0], fy=k[4], cx=k[2], cy=k[5], width=int(msg.width), height=int(msg.height),
                      distortion=tuple(float(v) for v in msg.d), distortion_model=msg.distortion_model)
