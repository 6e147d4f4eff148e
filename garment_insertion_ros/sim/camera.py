"""Synthetic RGB-D camera like a RealSense L515 (70 deg horizontal FOV), rendered with PyBullet's
TinyRenderer in DIRECT mode (no GPU or display needed).

Conventions (what perception/ back-projects with): depth is z along the optical axis in metres at the
scene scale (0 = no return); pixel (u, v) = (column, row); intrinsics (fx, fy, cx, cy) in pixels with
cx = (width - 1) / 2; ``world_T_camera`` is the optical frame (x right, y down, z forward) in the world,
translation in metres.
"""
import dataclasses

import numpy as np
import pybullet as p

from garment_insertion_ros.sim.world import SEG_BACKGROUND, SEG_BODY, SEG_GARMENT, SEG_GRIPPER


@dataclasses.dataclass
class CameraSpec:
    position: tuple = (0.0, 0.0, 4.0)      # normalised units
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (1.0, 0.0, 0.0)
    width: int = 320
    height: int = 240
    horizontal_fov_deg: float = 70.0       # L515 depth FOV is 70 x 55 deg
    near_m: float = 0.05                   # clipping planes in metres
    far_m: float = 9.0                     # L515 range
    depth_noise_m: float = 0.0             # Gaussian depth noise std (0: exact)
    dropout: float = 0.0                   # fraction of pixels with no return (depth 0)

    @classmethod
    def from_dict(cls, values):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f'unknown camera parameters: {sorted(unknown)}')
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})

    def intrinsics(self):
        fx = (self.width / 2.0) / np.tan(np.deg2rad(self.horizontal_fov_deg) / 2.0)
        return fx, fx, (self.width - 1) / 2.0, (self.height - 1) / 2.0, self.width, self.height


@dataclasses.dataclass
class CameraFrame:
    rgb: np.ndarray            # (H, W, 3) uint8
    depth: np.ndarray          # (H, W) float32 metres, 0 = invalid
    segmentation: np.ndarray   # (H, W) int32: 0 background, 1 garment, 2 body, 3 gripper
    intrinsics: tuple          # (fx, fy, cx, cy, width, height)
    world_T_camera: np.ndarray  # (4, 4), metres
    scale: float = 1.0         # metres per normalised unit


def optical_pose(spec, scale):
    """world_T_camera (4, 4) of the optical frame, translation in metres."""
    eye = np.asarray(spec.position, float)
    forward = np.asarray(spec.target, float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(spec.up, float))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, eye * scale
    return pose


def render(client, spec, scale, id_classes, rng=None):
    """Render a CameraFrame. ``id_classes`` maps PyBullet body ids to segmentation classes."""
    fx, fy, cx, cy, width, height = spec.intrinsics()
    vertical_fov = np.rad2deg(2 * np.arctan((height / 2.0) / fy))
    near, far = spec.near_m / scale, spec.far_m / scale
    view = p.computeViewMatrix(list(spec.position), list(spec.target), list(spec.up), physicsClientId=client)
    projection = p.computeProjectionMatrixFOV(vertical_fov, width / height, near, far, physicsClientId=client)
    _, _, rgba, depth_buffer, mask = p.getCameraImage(
        width, height, view, projection, renderer=p.ER_TINY_RENDERER,
        physicsClientId=client)
    rgba = np.asarray(rgba, np.uint8).reshape(height, width, 4)
    depth_buffer = np.asarray(depth_buffer, np.float64).reshape(height, width)
    mask = np.asarray(mask, np.int64).reshape(height, width)
    depth = far * near / (far - (far - near) * depth_buffer) * scale   # OpenGL depth buffer -> metres
    depth[depth >= 0.999 * spec.far_m] = 0.0                            # nothing hit (far plane): no return
    segmentation = np.full((height, width), SEG_BACKGROUND, np.int32)
    object_ids = np.where(mask >= 0, mask & ((1 << 24) - 1), -1)
    for body_id, cls in id_classes.items():
        segmentation[object_ids == body_id] = cls
    if rng is not None and (spec.depth_noise_m > 0 or spec.dropout > 0):
        valid = depth > 0
        depth = depth + rng.normal(0.0, spec.depth_noise_m, depth.shape) * valid
        depth[rng.random(depth.shape) < spec.dropout] = 0.0
    return CameraFrame(rgba[:, :, :3].copy(), depth.astype(np.float32), segmentation,
                       (fx, fy, cx, cy, width, height), optical_pose(spec, scale), scale)


def classes_for(world):
    """Segmentation classes of a ClothWorld's bodies."""
    classes = {world.cloth: SEG_GARMENT}
    classes.update({i: SEG_BODY for i in world.body_ids})
    classes.update({g: SEG_GRIPPER for g in world.grippers})
    return classes


def back_project(frame, stride=1):
    """World points (M, 3) in metres of all valid depth pixels, and their (M,) segmentation classes."""
    fx, fy, cx, cy, width, height = frame.intrinsics
    v, u = np.mgrid[0:height:stride, 0:width:stride]
    z = frame.depth[::stride, ::stride]
    valid = z > 0
    camera_points = np.stack([(u[valid] - cx) * z[valid] / fx, (v[valid] - cy) * z[valid] / fy, z[valid]], axis=1)
    world = camera_points @ frame.world_T_camera[:3, :3].T + frame.world_T_camera[:3, 3]
    return world, frame.segmentation[::stride, ::stride][valid]
