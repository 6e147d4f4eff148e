"""The body cloud carved by cameras beside the body: what they see through goes, what they see is added, and
what they cannot judge stays."""
import dataclasses

import numpy as np
import pytest

from garment_insertion_ros.perception import BodyViewConflict, InputError, PerceptionConfig, PerceptionPipeline
from garment_insertion_ros.perception.body_views import body_view, carved, seen_empty
from garment_insertion_ros.perception.synthetic import camera_intrinsics

from helpers.body_scene import DISTANCE, RADIUS, body_config, head_scene

CENTRE = np.array([0.0, 0.0, DISTANCE])


def side_camera(direction):
    """camera_T_view of a camera DISTANCE from the head's centre along ``direction`` (a unit vector at right
    angles to the scene camera's z axis), looking at the centre: the head then lies at (0, 0, DISTANCE) in its
    frame, as it does in the scene camera's, so ``head_scene()`` is its frame too."""
    z_view = -np.asarray(direction, float)
    y_view = np.cross(z_view, [0.0, 0.0, 1.0])
    x_view = np.cross(y_view, z_view)
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([x_view, y_view, z_view])
    transform[:3, 3] = CENTRE + DISTANCE * np.asarray(direction, float)
    return transform


SIDES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]


def off_sphere(points):
    return np.abs(np.linalg.norm(points - CENTRE, axis=1) - RADIUS)


def capture(side_directions, **body):
    frame = head_scene()
    config = body_config(carve_with_side_cameras=True, **body)
    side_frames = [(frame.rgb, frame.depth, frame.intrinsics, side_camera(d)) for d in side_directions]
    return PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics, side_frames=side_frames)


def test_cameras_beside_a_head_carve_the_extruded_cylinder_down_to_the_head():
    alone, carved_cloud = capture([]), capture(SIDES)
    assert carved_cloud.shape == alone.shape
    # Seen from the scene camera alone, the far half of the head is a cylinder as wide as its widest section.
    assert np.percentile(off_sphere(alone), 90) > 0.03
    # Carved by four cameras beside it, what is left lies on the head but for what no camera judged: the
    # pixels next to the silhouette (a depth discontinuity) and the head's far cap, which they see edge-on.
    error = off_sphere(carved_cloud)
    assert np.median(error) < 0.003 and np.percentile(error, 90) < 0.012
    # Nothing of the head the cameras see is lost: its side band has a cloud point within a few mm.
    directions = np.random.default_rng(0).normal(size=(4000, 3))
    surface = CENTRE + RADIUS * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    band = surface[np.abs(surface[:, 2] - DISTANCE) < 0.5 * RADIUS]
    gaps = np.linalg.norm(band[:, None] - carved_cloud[None], axis=2).min(axis=1)
    assert np.percentile(gaps, 99) < 0.012


def test_what_the_side_cameras_add_stays_within_the_scene_cameras_extended_silhouette():
    # With the contour extended only 3 cm, the side cameras' view of the head's far half is not added: the
    # cloud stands for the same part of the body with or without them (a head's, not its shoulders').
    alone, carved_cloud = capture([], depth_extent_m=0.03), capture(SIDES, depth_extent_m=0.03)
    assert carved_cloud[:, 2].max() <= alone[:, 2].max() + 0.002
    assert np.hypot(carved_cloud[:, 0], carved_cloud[:, 1]).max() < RADIUS + 0.01


def test_side_frames_are_not_used_unless_carving_is_configured():
    frame = head_scene()
    side_frames = [(frame.rgb, frame.depth, frame.intrinsics, side_camera(d)) for d in SIDES]
    alone = PerceptionPipeline(body_config()).capture_body(frame.rgb, frame.depth, frame.intrinsics)
    given = PerceptionPipeline(body_config()).capture_body(frame.rgb, frame.depth, frame.intrinsics,
                                                           side_frames=side_frames)
    assert np.array_equal(alone, given)


def test_a_view_drops_only_points_it_saw_through():
    intrinsics = camera_intrinsics(64, 48)
    depth = np.full((48, 64), 1.0, np.float32)
    depth[:, :8] = 0.0                                      # no return (dark hair, out of range)
    depth[:, 40:44] = 0.7                                   # something nearer beside the point's pixel
    garment = np.zeros_like(depth, bool)
    garment[:, 10:14] = True                                # the garment's colour (grown by its 2 px fringe)
    config = PerceptionConfig()
    view = body_view(depth, intrinsics, np.eye(4), config.body, config.depth, exclude=garment)

    def at(u, z):
        return [(u - intrinsics.cx) / intrinsics.fx * z, 0.0, z]
    points = np.array([at(32, 0.5),      # in front of the measured plane: seen through
                       at(32, 0.995),    # within the tolerance of it: kept
                       at(32, 1.5),      # behind it: hidden, kept
                       at(4, 0.5),       # on a pixel without a return: kept
                       at(12, 0.5),      # on the garment's pixels: kept
                       at(39, 0.9),      # in front of its pixel's depth, not of one 2 pixels away: kept
                       at(200, 0.5),     # outside the image: kept
                       [0.0, 0.0, -0.5]])  # behind the camera: kept
    assert seen_empty(points, view, 0.01).tolist() == [True, False, False, False, False, False, False, False]
    assert len(carved(points, [view], 0.01)) == len(view.surface) + 7


def test_a_side_camera_whose_pose_is_wrong_is_refused_not_used_to_cut_the_body():
    # The same camera given 5 cm off where it is: its depths then pass through the head the scene camera
    # measured, which a camera where it says it is never does.
    frame = head_scene()
    wrong = side_camera((1, 0, 0))
    wrong[:3, 3] += [0.0, 0.05, 0.0]
    pipeline = PerceptionPipeline(body_config(carve_with_side_cameras=True))
    with pytest.raises(BodyViewConflict) as refused:
        pipeline.capture_body(frame.rgb, frame.depth, frame.intrinsics,
                              side_frames=[(frame.rgb, frame.depth, frame.intrinsics, wrong)])
    assert refused.value.index == 0 and refused.value.share > 0.02


@pytest.mark.parametrize('field, value', [('carve_tolerance_m', -0.001), ('carve_edge_px', -1),
                                          ('carve_max_conflict', 1.5)])
def test_negative_carving_settings_are_refused(field, value):
    config = PerceptionConfig()
    with pytest.raises(InputError):
        dataclasses.replace(config, body=dataclasses.replace(config.body, **{field: value})).validate()
