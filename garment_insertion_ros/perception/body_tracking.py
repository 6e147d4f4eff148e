"""Body tracking: where the body captured before the task is now, frame by frame (a person who moves).

At capture, the body's measured surface (its depth pixels, not the garment's or the grippers') becomes the
reference model, next to the body cloud the pipeline captured (``PerceptionPipeline.capture_body``). Each
later frame's body surface is registered to that model by Open3D ICP, point-to-plane with a robust (Tukey)
kernel, coarse then fine, started from the last pose moved on at the last velocity (constant-velocity
prediction). The result is the body's rigid pose relative to its capture (camera optical frame, metres),
its velocity (of the captured cloud's centroid, and angular), and the captured cloud moved by that pose.
Well registered frames add the body surface the model lacks (what the garment hid at capture). The status
also says how many rotation axes the frame pins down only weakly (``weak_rotations``: a head's cap seen from
above turns on itself almost without changing its surface, so its rotation is the least certain part).

It fails closed: a frame with too few body points, a registration whose fitness or inlier RMSE is out of
bounds, or a pose that would mean the body jumped faster than ``max_speed_mps`` / ``max_angular_speed`` since
the last good frame gives ``ok=False`` with its ``status`` and no moved cloud, and leaves the tracker's
state as it was (the next frame is predicted from the last good one, and also tried from the last pose
itself). Consumers must then treat the body as unknown (the planner's body-age check holds).

Plain numpy / OpenCV / Open3D, no rclpy::

    tracker = BodyTracker(BodyTrackingConfig())
    surface = body_surface_points(rgb, depth, intrinsics, perception_config, tracker.config)   # (M, 3) camera
    tracker.capture(surface, body_cloud, stamp_s)          # with the pipeline's captured body (N_b, 3)
    result = tracker.track(body_surface_points(...), stamp_s)
    result.ok, result.status, result.pose (4, 4), result.linear_velocity, result.angular_velocity, result.body
"""
import dataclasses
import time

import cv2
import numpy as np
import open3d as o3d

from .errors import InputError
from .geometry import Intrinsics, back_project
from .inputs import validate_frame
from .segmentation import close_gaps, colour_mask, depth_range_mask, garment_mask, to_hsv

# Failure statuses (BodyTrack.status when ok is False)
NOT_CAPTURED = 'not_captured'
TOO_FEW_POINTS = 'too_few_points'
LOW_FITNESS = 'low_fitness'
HIGH_RMSE = 'high_rmse'
JUMP = 'jump'
STALE_FRAME = 'stale_frame'
FAILURES = (NOT_CAPTURED, TOO_FEW_POINTS, LOW_FITNESS, HIGH_RMSE, JUMP, STALE_FRAME)


@dataclasses.dataclass(frozen=True)
class BodyTrackingConfig:
    voxel_size_m: float = 0.004            # surface points are thinned to this spacing (speed, even weight)
    normal_radius_m: float = 0.015         # model normals: neighbours within this (at most 30)
    correspondence_m: tuple = (0.03, 0.012)  # ICP stages: largest point-to-model distance that counts
    iterations: tuple = (20, 20)           # ICP iterations per stage
    kernel_scale_m: float = 0.01           # Tukey kernel width: residuals beyond it weigh nothing
    erode_px: int = 2                      # body mask eroded by this: its rim mixes depths of what is behind
    # Bilateral depth smoothing before back-projection: without it a head's weakly pinned rotation follows
    # the sensor noise (measured on the fake robot, head stepping back under the garment, 4 seeds: median
    # error of the moved cloud's farthest point 5.2-16.1 mm, max 39-212 mm; with 2 px: 2.0-5.3, 5.5-39 mm).
    depth_smoothing_px: int = 2
    depth_smoothing_m: float = 0.005       # its range kernel: depths this far apart hardly mix
    min_points: int = 60                   # fewer body surface points (after thinning) fails the frame
    min_fitness: float = 0.5               # share of the frame's body points matched by the model
    max_rmse_m: float = 0.006              # inlier RMSE of the fine stage
    max_speed_mps: float = 0.5             # a faster jump of the centroid since the last good frame fails it
    max_angular_speed: float = 2.0         # rad/s, likewise
    max_prediction_s: float = 0.5          # the constant-velocity prediction extrapolates at most this far
    velocity_smoothing: float = 0.5        # weight of the newest frame in the velocity estimate (1: no smoothing)
    # The model grows by what good frames see of the body that it lacks (the garment hid it at capture):
    # else those points pair with the model's rim and pull the pose (measured: 1.5 deg on a noiseless head).
    grow_min_fitness: float = 0.6          # frames registered at least this well (new surface lowers the fitness)
    grow_max_rmse_m: float = 0.004         # and this tightly add to the model
    grow_distance_m: float = 0.008         # their points farther than this from the model are added
    max_model_points: int = 8000           # the model is thinned to voxel_size_m beyond this
    degenerate_ratio: float = 0.04         # a rotation pinned by less than this share of the translation's
                                           # information counts as weak (BodyTracker._weak_rotations)

    def __post_init__(self):
        positive = ('voxel_size_m', 'normal_radius_m', 'kernel_scale_m', 'max_rmse_m', 'max_speed_mps',
                    'max_angular_speed')
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f'body tracking {name} must be > 0, got {value!r}')
        if len(self.correspondence_m) != len(self.iterations) or not self.correspondence_m:
            raise InputError('body tracking needs one iteration count per correspondence distance')
        if not 0 <= self.min_fitness <= 1 or not 0 < self.velocity_smoothing <= 1:
            raise InputError('body tracking min_fitness must be in [0, 1] and velocity_smoothing in (0, 1]')
        if self.min_points < 6 or self.erode_px < 0 or self.max_prediction_s < 0 or self.depth_smoothing_px < 0:
            raise InputError('body tracking min_points must be >= 6, erode_px, depth_smoothing_px and '
                             'max_prediction_s >= 0')


@dataclasses.dataclass
class BodyTrack:
    ok: bool
    status: str                     # 'captured', 'tracking', or one of FAILURES
    detail: str = ''
    stamp_s: float = 0.0
    pose: np.ndarray = None         # (4, 4) camera frame: current = pose @ captured (the last good one on failure)
    linear_velocity: np.ndarray = None   # (3,) m/s of the captured cloud's centroid, camera frame
    angular_velocity: np.ndarray = None  # (3,) rad/s, camera frame
    body: np.ndarray = None         # (N_b, 3) the captured cloud moved by ``pose``; None when not ok
    fitness: float = 0.0
    inlier_rmse_m: float = 0.0
    points: int = 0                 # body surface points registered
    weak_rotations: int = 0         # rotation axes the frame pins down only weakly (a rounded body's cap)
    timings_ms: dict = dataclasses.field(default_factory=dict)

    def summary(self):
        """JSON-ready: status, detail, fitness, RMSE, points, speeds, timings."""
        out = {'ok': self.ok, 'status': self.status, 'detail': self.detail, 'points': self.points,
               'weak_rotations': self.weak_rotations,
               'fitness': round(float(self.fitness), 4), 'inlier_rmse_mm': round(1e3 * float(self.inlier_rmse_m), 3),
               'timings_ms': {k: round(v, 2) for k, v in self.timings_ms.items()}}
        if self.pose is not None:
            out['translation_mm'] = [round(1e3 * v, 2) for v in self.pose[:3, 3]]
            out['rotation_deg'] = round(float(np.rad2deg(np.linalg.norm(rotation_vector(self.pose[:3, :3])))), 3)
        if self.linear_velocity is not None:
            out['speed_mps'] = round(float(np.linalg.norm(self.linear_velocity)), 4)
            out['angular_speed'] = round(float(np.linalg.norm(self.angular_velocity)), 4)
        return out


# ---- small SE(3) helpers ------------------------------------------------------------------------------
def rotation_vector(matrix):
    """(3, 3) rotation -> axis * angle (rad)."""
    rotvec, _ = cv2.Rodrigues(np.asarray(matrix, np.float64))
    return rotvec.ravel()


def rotation_matrix(rotvec):
    matrix, _ = cv2.Rodrigues(np.asarray(rotvec, np.float64).reshape(3, 1))
    return matrix


def _apply(pose, points):
    return np.asarray(points, np.float64) @ pose[:3, :3].T + pose[:3, 3]


def pose_change(before, after):
    """The rotation angle (rad) from pose ``before`` to pose ``after``."""
    return float(np.linalg.norm(rotation_vector(after[:3, :3] @ before[:3, :3].T)))


# ---- body pixels -> surface points -----------------------------------------------------------------------
def body_pixel_mask(rgb, depth, perception_config):
    """The pixels measured on the body: in the body's depth range, not garment- or gripper-coloured
    (the same exclusions the body capture makes), in the largest connected region."""
    garment = perception_config.garment
    hsv = to_hsv(rgb)
    exclude = garment_mask(hsv, depth, garment.colour, garment.depth_range_m, garment.closing_px)
    occluders = colour_mask(hsv, garment.occluders)
    if occluders is not None:
        exclude |= occluders
    mask = depth_range_mask(depth, perception_config.body.depth_range_m) & ~exclude
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count <= 1:
        return np.zeros_like(mask)
    # Every sizeable region, not only the largest: a garment band across the body cuts it in two, and the
    # part beyond the band is what pins the rotation of a rounded body (a head's cap alone slides on itself).
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= max(perception_config.body.min_area_px, 0.1 * areas.max())) + 1
    return np.isin(labels, keep)


def body_surface_points(rgb, depth, intrinsics, perception_config, tracking_config=None, mask=None):
    """(M, 3) camera-frame points of the body's measured surface in one frame. ``mask`` overrides the body
    pixels (e.g. a segmentation from elsewhere); the mask is eroded by ``erode_px`` either way, so the
    silhouette's rim (depths mixed with what is behind it) and the edges next to the garment stay out, and
    the depth is smoothed (``depth_smoothing_px``, BodyTrackingConfig)."""
    tracking_config = tracking_config or BodyTrackingConfig()
    erode_px, smoothing_px = tracking_config.erode_px, tracking_config.depth_smoothing_px
    intrinsics = validate_frame(rgb, depth, intrinsics)
    mask = body_pixel_mask(rgb, depth, perception_config) if mask is None else np.asarray(mask, bool)
    if mask.shape != depth.shape:
        raise InputError(f'body mask {mask.shape} and depth {depth.shape} differ in size')
    in_range = depth_range_mask(depth, perception_config.body.depth_range_m)
    if erode_px > 0 and mask.any():
        # Single dropped pixels are closed first, or the erosion would grow each into a hole of its own.
        filled = close_gaps(mask, 3)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * erode_px + 1, 2 * erode_px + 1))
        mask = (cv2.erode(filled.astype(np.uint8), kernel) > 0) & mask
    mask = mask & in_range
    rows, cols = np.nonzero(mask)
    if smoothing_px > 0:
        depth = smoothed_depth(depth, smoothing_px, tracking_config.depth_smoothing_m)
    return back_project(cols, rows, depth[rows, cols], Intrinsics.from_any(intrinsics))


def smoothed_depth(depth, radius_px, range_m):
    """Edge-preserving (bilateral) smoothing of a depth image in metres: the sensor's noise, which a rounded
    body's weakly pinned rotation would otherwise follow from frame to frame. Pixels farther than a few
    ``range_m`` in depth (other surfaces, no return) hardly weigh."""
    z = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
    return cv2.bilateralFilter(z, 2 * int(radius_px) + 1, float(range_m), float(radius_px))


# ---- the tracker ------------------------------------------------------------------------------------------
def _cloud(points):
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))


class BodyTracker:
    def __init__(self, config=None):
        self.config = config or BodyTrackingConfig()
        self.model = None           # open3d cloud with normals: the reference surface, camera frame at capture
        self.body = None            # (N_b, 3) the captured body cloud
        self.centroid = None        # (3,) of the captured cloud
        self.pose = np.eye(4)       # last good pose
        self.stamp_s = None         # of the last good frame
        self.linear_velocity = np.zeros(3)
        self.angular_velocity = np.zeros(3)
        self.frames = self.failures = 0
        self.model_growths = 0
        self.last = None            # BodyTrack of the last frame

    @property
    def captured(self):
        return self.model is not None

    def reset(self):
        self.__init__(self.config)

    def _thin(self, points):
        points = np.asarray(points, np.float64).reshape(-1, 3)
        points = points[np.all(np.isfinite(points), axis=1)]
        return _cloud(points).voxel_down_sample(self.config.voxel_size_m)

    def capture(self, surface_points, body_cloud, stamp_s):
        """Take the body's surface in this frame (M, 3) as the model and ``body_cloud`` (N_b, 3) as what is
        moved and published; the pose restarts at identity. Returns the BodyTrack of the capture frame."""
        body = np.asarray(body_cloud, np.float64)
        if body.ndim != 2 or body.shape[1] != 3 or not len(body) or not np.all(np.isfinite(body)):
            raise InputError(f'captured body cloud must be finite (N, 3), got shape {body.shape}')
        model = self._thin(surface_points)
        if len(model.points) < self.config.min_points:
            raise InputError(f'only {len(model.points)} body surface points at capture, need '
                             f'{self.config.min_points}')
        model.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=self.config.normal_radius_m, max_nn=30))
        model.orient_normals_towards_camera_location(np.zeros(3))
        self.reset()
        self.model, self.body, self.centroid = model, body, body.mean(axis=0)
        model_points = np.asarray(model.points)
        # the length that makes rotations and translations comparable: the model's RMS radius
        self._lever_m = max(float(np.sqrt(np.mean(np.sum((model_points - self.centroid) ** 2, axis=1)))), 1e-3)
        self.stamp_s = float(stamp_s)
        self.last = BodyTrack(True, 'captured', stamp_s=self.stamp_s, pose=np.eye(4), linear_velocity=np.zeros(3),
                              angular_velocity=np.zeros(3), body=body.copy(), fitness=1.0,
                              points=len(model.points))
        return self.last

    def predicted_pose(self, stamp_s):
        """The last good pose moved on at the last velocity to ``stamp_s`` (at most max_prediction_s ahead)."""
        elapsed = min(max(float(stamp_s) - self.stamp_s, 0.0), self.config.max_prediction_s)
        centre = _apply(self.pose, self.centroid)
        step = np.eye(4)
        step[:3, :3] = rotation_matrix(self.angular_velocity * elapsed)
        step[:3, 3] = centre - step[:3, :3] @ centre + self.linear_velocity * elapsed
        return step @ self.pose

    def _register(self, frame, init_pose):
        """ICP of the frame's points onto the model from ``init_pose`` -> (pose, fitness, inlier RMSE at the
        fine distance, weakly pinned rotation axes)."""
        registration = o3d.pipelines.registration
        estimation = registration.TransformationEstimationPointToPlane(
            registration.TukeyLoss(k=self.config.kernel_scale_m))
        frame_to_model = np.linalg.inv(init_pose)
        for distance, iterations in zip(self.config.correspondence_m, self.config.iterations):
            result = registration.registration_icp(
                frame, self.model, distance, frame_to_model, estimation,
                registration.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6,
                                                    max_iteration=int(iterations)))
            frame_to_model = np.asarray(result.transformation)
        pose = np.linalg.inv(frame_to_model)
        evaluation = registration.evaluate_registration(frame, self.model, self.config.correspondence_m[-1],
                                                        frame_to_model)
        return pose, float(evaluation.fitness), float(evaluation.inlier_rmse), self._weak_rotations(frame, pose)

    # Degeneracy (a rounded body seen from one side: a head's cap turns on itself without changing its
    # surface): the point-to-plane information says which rotations a frame pins down once the translation
    # is free (the Schur complement of the rotation block, after Zhang, Kaess and Singh, "On degeneracy of
    # optimization-based state estimation problems", ICRA 2016). About a weakly pinned axis the registered
    # rotation is uncertain: the visible surface is placed right, the unseen rest of the cloud less so.
    # Measured on the scenes' first frames, rotation information over the largest translation one: head
    # 0.015, 0.026, 0.10 (without ears 0.020, 0.025, 0.050), hand 0.055, 0.10, 0.70. Holding the prediction
    # about the weak axes (with or without a likelihood-ratio test for turning) was tried and measured no
    # better overall (it lags real nods), so it is only reported (BodyTrack.weak_rotations).
    def _weak_rotations(self, frame, pose):
        """How many rotation axes the frame pins down weakly at ``pose`` (0-3)."""
        pairs = np.asarray(o3d.pipelines.registration.evaluate_registration(
            frame, self.model, self.config.correspondence_m[-1], np.linalg.inv(pose)).correspondence_set)
        if len(pairs) < 6:
            return 3
        model_points = _apply(pose, np.asarray(self.model.points)[pairs[:, 1]])
        normals = np.asarray(self.model.normals)[pairs[:, 1]] @ pose[:3, :3].T
        lever = np.cross(model_points - _apply(pose, self.centroid), normals) / self._lever_m
        rotation, coupling, translation = lever.T @ lever, lever.T @ normals, normals.T @ normals
        translation_values = np.linalg.eigvalsh(translation)
        if translation_values[0] <= 1e-9 * translation_values[-1]:
            return 3
        schur = rotation - coupling @ np.linalg.solve(translation, coupling.T)
        return int(np.sum(np.linalg.eigvalsh(schur) < self.config.degenerate_ratio * translation_values[-1]))

    def _judge(self, pose, fitness, rmse, elapsed):
        """'' when the registration is acceptable, else (status, detail)."""
        config = self.config
        if fitness < config.min_fitness:
            return LOW_FITNESS, f'fitness {fitness:.2f} below {config.min_fitness:.2f}'
        if rmse > config.max_rmse_m:
            return HIGH_RMSE, f'inlier RMSE {rmse * 1e3:.1f} mm above {config.max_rmse_m * 1e3:.1f} mm'
        moved = np.linalg.norm(_apply(pose, self.centroid) - _apply(self.pose, self.centroid))
        turned = pose_change(self.pose, pose)
        if moved > config.max_speed_mps * elapsed or turned > config.max_angular_speed * elapsed:
            return JUMP, (f'{moved * 1e3:.0f} mm and {np.rad2deg(turned):.1f} deg in {elapsed:.3f} s: faster '
                          f'than {config.max_speed_mps} m/s or {config.max_angular_speed} rad/s')
        return ''

    def track(self, surface_points, stamp_s):
        """One frame's body surface (M, 3) camera frame, stamped ``stamp_s`` (s) -> BodyTrack."""
        started = time.perf_counter()
        stamp_s = float(stamp_s)
        self.frames += 1
        if not self.captured:
            return self._fail(NOT_CAPTURED, 'no body captured yet', stamp_s, started)
        elapsed = stamp_s - self.stamp_s
        if not elapsed > 0:
            return self._fail(STALE_FRAME, f'frame stamped {elapsed:.3f} s after the last tracked one', stamp_s,
                              started)
        frame = self._thin(surface_points)
        timings = {'thin': (time.perf_counter() - started) * 1e3}
        count = len(frame.points)
        if count < self.config.min_points:
            return self._fail(TOO_FEW_POINTS, f'{count} body surface points, need {self.config.min_points}',
                              stamp_s, started, points=count, timings=timings)
        # From the constant-velocity prediction, and from the last pose itself when that fails (a stop
        # or a turn-around after a fast motion is then not mistaken for a failure)
        candidates = [self.predicted_pose(stamp_s)]
        if not np.allclose(candidates[0], self.pose):
            candidates.append(self.pose)
        best = None
        for init in candidates:
            pose, fitness, rmse, weak = self._register(frame, init)
            verdict = self._judge(pose, fitness, rmse, elapsed)
            if not verdict or best is None or fitness > best[1]:
                best = (pose, fitness, rmse, verdict, weak)
            if not verdict:
                break
        timings['icp'] = (time.perf_counter() - started) * 1e3 - timings['thin']
        pose, fitness, rmse, verdict, weak = best
        if verdict:
            return self._fail(verdict[0], verdict[1], stamp_s, started, points=count, fitness=fitness, rmse=rmse,
                              timings=timings)
        self._update_velocity(pose, elapsed)
        self.pose, self.stamp_s = pose, stamp_s
        if fitness >= self.config.grow_min_fitness and rmse <= self.config.grow_max_rmse_m:
            self._grow(frame, pose)
        timings['total'] = (time.perf_counter() - started) * 1e3
        self.last = BodyTrack(True, 'tracking', stamp_s=stamp_s, pose=pose.copy(),
                              linear_velocity=self.linear_velocity.copy(), angular_velocity=self.angular_velocity.copy(),
                              body=_apply(pose, self.body), fitness=fitness, inlier_rmse_m=rmse, points=count,
                              weak_rotations=weak, timings_ms=timings)
        return self.last

    def _grow(self, frame, pose):
        """Add the frame's points (moved back to the capture pose) that the model lacks."""
        seen = _cloud(_apply(np.linalg.inv(pose), np.asarray(frame.points)))
        distance = np.asarray(seen.compute_point_cloud_distance(self.model))
        new = np.flatnonzero(distance > self.config.grow_distance_m)
        if not len(new):
            return
        merged = _cloud(np.vstack([np.asarray(self.model.points), np.asarray(seen.points)[new]]))
        if len(merged.points) > self.config.max_model_points:
            merged = merged.voxel_down_sample(self.config.voxel_size_m)
        merged.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=self.config.normal_radius_m, max_nn=30))
        self.model = merged
        self.model_growths += 1

    def _update_velocity(self, pose, elapsed):
        linear = (_apply(pose, self.centroid) - _apply(self.pose, self.centroid)) / elapsed
        angular = rotation_vector(pose[:3, :3] @ self.pose[:3, :3].T) / elapsed
        weight = self.config.velocity_smoothing
        self.linear_velocity = weight * linear + (1 - weight) * self.linear_velocity
        self.angular_velocity = weight * angular + (1 - weight) * self.angular_velocity

    def _fail(self, status, detail, stamp_s, started, points=0, fitness=0.0, rmse=0.0, timings=None):
        self.failures += 1
        timings = dict(timings or {})
        timings['total'] = (time.perf_counter() - started) * 1e3
        self.last = BodyTrack(False, status, detail, stamp_s, pose=self.pose.copy(),
                              linear_velocity=self.linear_velocity.copy(), angular_velocity=self.angular_velocity.copy(),
                              body=None, fitness=fitness, inlier_rmse_m=rmse, points=points, timings_ms=timings)
        return self.last


__all__ = ['BodyTracker', 'BodyTrackingConfig', 'BodyTrack', 'body_pixel_mask', 'body_surface_points', 'FAILURES',
           'NOT_CAPTURED', 'TOO_FEW_POINTS', 'LOW_FITNESS', 'HIGH_RMSE', 'JUMP', 'STALE_FRAME']
