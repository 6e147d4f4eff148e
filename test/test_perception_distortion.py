"""A camera driver's unrectified colour image (the depth registered to it) comes with its lens distortion in
CameraInfo.D (REP 104: plumb_bob, rational_polynomial, equidistant). Perception back-projects through it
(perception/geometry.py); before, it ignored D, and an opening near the image's edge came out 15 mm off."""
import dataclasses

import cv2
import numpy as np
import pytest

from garment_insertion_ros.perception import InputError, PerceptionConfig, PerceptionPipeline, transform_points
from garment_insertion_ros.perception.geometry import Intrinsics, back_project, project
from helpers.lens import WIDE_LENS, through_lens

CAMERA = dict(fx=300.0, fy=300.0, cx=161.3, cy=118.7, width=320, height=240)


def brown_conrady(points, d):
    """Pixels of camera-frame points through OpenCV's radial-tangential model, written out (REP 104)."""
    k1, k2, p1, p2, k3 = d
    x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([CAMERA['fx'] * xd + CAMERA['cx'], CAMERA['fy'] * yd + CAMERA['cy']], axis=-1)


def equidistant(points, d):
    """Pixels through the fisheye (Kannala-Brandt) model, written out."""
    x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
    r = np.hypot(x, y)
    theta = np.arctan(r)
    theta_d = theta * (1 + d[0] * theta ** 2 + d[1] * theta ** 4 + d[2] * theta ** 6 + d[3] * theta ** 8)
    scale = np.where(r > 0, theta_d / np.maximum(r, 1e-12), 1.0)
    return np.stack([CAMERA['fx'] * x * scale + CAMERA['cx'], CAMERA['fy'] * y * scale + CAMERA['cy']], axis=-1)


def points_in_view(count=400, seed=0):
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.4, 1.5, count)
    u, v = rng.uniform(0, CAMERA['width'], count), rng.uniform(0, CAMERA['height'], count)
    return np.stack([(u - CAMERA['cx']) / CAMERA['fx'] * z, (v - CAMERA['cy']) / CAMERA['fy'] * z, z], axis=-1)


@pytest.mark.parametrize('model, d, forward', [
    ('plumb_bob', WIDE_LENS, brown_conrady),
    ('rational_polynomial', WIDE_LENS[:4] + (0.0, 0.0, 0.0, 0.0), lambda p, d: brown_conrady(p, WIDE_LENS)),
    ('equidistant', (0.05, -0.02, 0.004, -0.001), equidistant),
])
def test_pixels_of_a_distorted_image_back_project_onto_their_points(model, d, forward):
    lens = Intrinsics(**CAMERA, distortion=d, distortion_model=model)
    points = points_in_view()
    pixels = forward(points, d)
    np.testing.assert_allclose(project(points, lens), pixels, atol=1e-6)
    back = back_project(pixels[:, 0], pixels[:, 1], points[:, 2], lens)
    np.testing.assert_allclose(back, points, atol=1e-6)
    ignoring_d = back_project(pixels[:, 0], pixels[:, 1], points[:, 2], Intrinsics(**CAMERA))
    assert np.abs(ignoring_d - points).max() > 0.005     # what D is worth at the image's edge


def test_a_distortion_it_cannot_follow_is_a_clear_error():
    with pytest.raises(InputError, match='not supported.*rectify'):
        Intrinsics(**CAMERA, distortion=(0.1, 0.0, 0.0, 0.0, 0.0), distortion_model='inverse_brown_conrady')
    with pytest.raises(InputError, match='coefficients'):
        Intrinsics(**CAMERA, distortion=(0.1, 0.0, 0.0), distortion_model='plumb_bob')
    # a rectified image's CameraInfo: any model name, D all zeros or empty (e.g. Gazebo's)
    assert not Intrinsics(**CAMERA, distortion=(0.0,) * 5, distortion_model='inverse_brown_conrady').distorted
    assert not Intrinsics(**CAMERA, distortion=(), distortion_model='plumb_bob').distorted
    # plumb_bob with 8 coefficients, the last three zero (a driver's CameraInfo seen in the wild): followed
    eight = Intrinsics(**CAMERA, distortion=WIDE_LENS + (0.0, 0.0, 0.0), distortion_model='plumb_bob')
    np.testing.assert_allclose(project(points_in_view(), eight), brown_conrady(points_in_view(), WIDE_LENS), atol=1e-6)


env_module = pytest.importorskip('garment_insertion_ros.sim.env')
from garment_insertion_ros.perception.appearance import SKIN_TONES  # noqa: E402
from garment_insertion_ros.perception.sim_frames import compose, fine_render  # noqa: E402
from garment_insertion_ros.sim.scene import load_scene  # noqa: E402


def opening_error_mm(scene_name, camera_shift):
    """Mean distance of the perceived opening to the true one (mm) for: the pinhole frame, the frame through
    the wide lens with its D given, and the same frame with D left out; the scene's camera aimed aside so
    the opening sits near the image's edge, where the lens bends most."""
    scene = load_scene(scene_name)
    target = np.asarray(scene.camera.target, float) + np.array([0.0, camera_shift, 0.0])
    env = env_module.InsertionEnv(dataclasses.replace(scene, camera=dataclasses.replace(scene.camera,
                                                                                        target=tuple(target))))
    try:
        env.reset(1)
        fine = fine_render(env)
        camera_T_world = np.linalg.inv(fine.world_T_camera)
        truth = transform_points(env.opening_points() * env.scene.scale, camera_T_world)
        grippers = transform_points(env.gripper_positions() * env.scene.scale, camera_T_world)
        anchors = (env.gripper_indices, grippers)
    finally:
        env.close()
    frame = compose(fine, 'realistic', 'red', SKIN_TONES[1], np.random.default_rng(0))
    pinhole = Intrinsics.from_any(frame.intrinsics)
    rgb = through_lens(frame.rgb, pinhole, WIDE_LENS, cv2.INTER_LINEAR)
    depth = through_lens(frame.depth, pinhole, WIDE_LENS, cv2.INTER_NEAREST)   # no depth blended across edges
    lens = dataclasses.replace(pinhole, distortion=WIDE_LENS, distortion_model='plumb_bob')

    def error(rgb, depth, intrinsics):
        pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
        pipeline.capture_body(rgb, depth, intrinsics)
        opening = pipeline.process(rgb, depth, intrinsics, anchors=anchors).opening
        return 1e3 * np.linalg.norm(opening[:, None] - truth[None], axis=2).min(axis=1).mean()
    return error(frame.rgb, frame.depth, pinhole), error(rgb, depth, lens), error(rgb, depth, pinhole), \
        (project(truth, pinhole).mean(axis=0)[0] - pinhole.cx) / pinhole.width


@pytest.mark.parametrize('scene_name, camera_shift', [('jacket_hand', 2.5), ('gown_head', 1.5)])
def test_an_opening_near_the_edge_of_a_distorted_image_is_found_as_in_a_rectified_one(scene_name, camera_shift):
    pinhole_mm, with_d_mm, without_d_mm, offset = opening_error_mm(scene_name, camera_shift)
    assert abs(offset) > 0.22     # the opening lies well off the image's centre (in image widths)
    assert with_d_mm <= pinhole_mm + 3.0
    assert without_d_mm >= with_d_mm + 4.0       # at 320 x 240: 15.2 against 2.3 (jacket), 14.6 against 8.2 (gown)
