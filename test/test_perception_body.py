"""Body cloud: silhouette contour extended along the camera z axis, N_b points of even density."""
import numpy as np
import pytest

from garment_insertion_ros.perception import BodyNotFound, PerceptionPipeline, transform_points
from garment_insertion_ros.perception.body import extend_along_camera_axis
from garment_insertion_ros.perception.synthetic import Band
from helpers.body_scene import (DISTANCE, EXTENT, PIXEL, RADIUS, SILHOUETTE_RADIUS, SILHOUETTE_Z, body_config,
                                head_scene)

def nearest_neighbour_distances(points):
    distances = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(distances, np.inf)
    return distances.min(axis=1)


def test_contour_is_extended_along_the_camera_axis():
    frame = head_scene()
    config = body_config()
    body = PerceptionPipeline(config).capture_body(frame.rgb, frame.depth, frame.intrinsics)
    assert body.shape == (config.body.num_points, 3)
    # Every point sits on the silhouette circle, up to the edge pixels' quantisation (x, y unchanged
    # by the extension) ...
    assert np.abs(np.hypot(body[:, 0], body[:, 1]) - SILHOUETTE_RADIUS).max() < 2.5 * PIXEL
    # ... from the silhouette's depth to the configured extent behind it, filled throughout. Edge pixels
    # lie up to a pixel inside the silhouette, where the sphere is already nearer by sqrt(2 R pixel).
    edge_depth_error = np.sqrt(2 * RADIUS * 1.5 * PIXEL)
    assert SILHOUETTE_Z - edge_depth_error < body[:, 2].min() <= SILHOUETTE_Z + 0.002
    assert SILHOUETTE_Z + EXTENT - edge_depth_error < body[:, 2].max() <= SILHOUETTE_Z + EXTENT + 0.002
    layers, _ = np.histogram(body[:, 2], bins=5)
    assert layers.min() > 0.1 * len(body)


def test_extension_keeps_x_y_and_steps_evenly_in_z():
    contour = np.array([[0.1, 0.0, 0.5], [0.0, 0.1, 0.52]])
    extended = extend_along_camera_axis(contour, 0.1, 0.025)
    assert extended.shape == (10, 3)
    for point in contour:
        column = extended[np.all(extended[:, :2] == point[:2], axis=1)]
        assert np.allclose(np.sort(column[:, 2]), point[2] + np.linspace(0, 0.1, 5))


def test_body_points_have_even_density():
    frame = head_scene()
    body = PerceptionPipeline(body_config()).capture_body(frame.rgb, frame.depth, frame.intrinsics)
    spacing = nearest_neighbour_distances(body)
    assert spacing.std() / spacing.mean() < 0.3


def test_visible_surface_can_be_kept_too():
    frame = head_scene()
    body = PerceptionPipeline(body_config(include_visible_surface=True)).capture_body(
        frame.rgb, frame.depth, frame.intrinsics)
    assert body[:, 2].min() == pytest.approx(DISTANCE - RADIUS, abs=0.004)   # the top of the head


def test_garment_crossing_the_silhouette_neither_counts_as_body_nor_cuts_it():
    # A band in front of the head whose image crosses the head's outline twice.
    band = Band(centre=(0.03, 0.0, 0.45), semi_axes=(0.06, 0.06), height=0.01)
    frame = head_scene(band)
    body = PerceptionPipeline(body_config()).capture_body(frame.rgb, frame.depth, frame.intrinsics)
    assert np.abs(np.hypot(body[:, 0], body[:, 1]) - SILHOUETTE_RADIUS).max() < 2.5 * PIXEL
    sectors = np.floor((np.arctan2(body[:, 1], body[:, 0]) + np.pi) / (2 * np.pi) * 36).astype(int)
    assert len(np.unique(sectors)) == 36       # the whole outline, also where the band crosses it
    assert body[:, 2].min() > 0.5              # no point at the band's depth (0.45)


def test_nothing_in_the_depth_range():
    frame = head_scene()
    with pytest.raises(BodyNotFound):
        PerceptionPipeline(body_config(depth_range_m=[2.0, 3.0])).capture_body(
            frame.rgb, frame.depth, frame.intrinsics)


def test_transform_to_a_base_frame():
    angle = np.radians(30)
    base_T_camera = np.array([[np.cos(angle), -np.sin(angle), 0, 0.1],
                              [np.sin(angle), np.cos(angle), 0, -0.2],
                              [0, 0, 1, 1.5],
                              [0, 0, 0, 1]])
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.5]])
    moved = transform_points(points, base_T_camera)
    assert np.allclose(moved[0], [0.1, -0.2, 1.5])
    assert np.allclose(moved[1], [0.1 + np.cos(angle), -0.2 + np.sin(angle), 2.0])
    with pytest.raises(ValueError):
        transform_points(points, np.eye(3))
