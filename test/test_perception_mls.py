"""MLS smoothing: noise on known surfaces/curves falls, clean geometry stays put."""
import numpy as np
import pytest

from garment_insertion_ros.perception import pcl_reference
from garment_insertion_ros.perception.mls import mls_smooth

RNG = np.random.default_rng(7)


def noisy_plane(count=1500, noise=0.002):
    xy = RNG.uniform(-0.1, 0.1, (count, 2))
    return np.column_stack([xy, 0.5 + RNG.normal(0.0, noise, count)])


def interior(points, margin=0.03):
    """Points away from the sample's border, where a local fit has neighbours on every side."""
    return np.all(np.abs(points[:, :2]) < 0.1 - margin, axis=1)


@pytest.mark.parametrize('order', [1, 2])
def test_noisy_plane_rms_falls(order):
    points = noisy_plane()
    smoothed = mls_smooth(points, radius=0.02, order=order, manifold='surface')
    inside = interior(points)
    before = np.sqrt(np.mean((points[inside, 2] - 0.5) ** 2))
    after = np.sqrt(np.mean((smoothed[inside, 2] - 0.5) ** 2))
    assert after < 0.4 * before


def test_clean_plane_unchanged():
    xy = RNG.uniform(-0.1, 0.1, (800, 2))
    points = np.column_stack([xy, 0.3 * xy[:, 0] + 0.5])   # tilted, exactly planar
    smoothed = mls_smooth(points, radius=0.02, order=2, manifold='surface')
    assert np.max(np.abs(smoothed - points)) < 1e-6


def test_noisy_sphere_rms_falls_and_order_two_beats_a_plane():
    directions = RNG.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radius = 0.1
    points = directions * (radius + RNG.normal(0.0, 0.002, 2000))[:, None]

    def rms_to_sphere(p):
        return np.sqrt(np.mean((np.linalg.norm(p, axis=1) - radius) ** 2))

    quadratic = rms_to_sphere(mls_smooth(points, radius=0.03, order=2, manifold='surface'))
    planar = rms_to_sphere(mls_smooth(points, radius=0.03, order=1, manifold='surface'))
    assert quadratic < 0.45 * rms_to_sphere(points)
    assert quadratic < planar   # a plane through the neighbours' centroid cuts inside the sphere


def test_curve_mode_smooths_a_noisy_circle_and_surface_mode_cannot():
    angles = RNG.uniform(0, 2 * np.pi, 300)
    circle = np.column_stack([0.15 * np.cos(angles), 0.15 * np.sin(angles), np.full(300, 0.6)])
    points = circle + RNG.normal(0.0, 0.002, circle.shape)

    def rms_to_circle(p):
        return np.sqrt(np.mean((np.hypot(p[:, 0], p[:, 1]) - 0.15) ** 2 + (p[:, 2] - 0.6) ** 2))

    curve = rms_to_circle(mls_smooth(points, radius=0.02, manifold='curve'))
    surface = rms_to_circle(mls_smooth(points, radius=0.02, manifold='surface'))
    assert curve < 0.55 * rms_to_circle(points)
    assert curve < surface   # a surface fit removes only one of the two perpendicular noise directions


def test_isolated_points_are_left_alone():
    points = np.array([[0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [1.0, 1.0, 0.7]])
    assert np.array_equal(mls_smooth(points, radius=0.01), points)


@pytest.mark.parametrize('kwargs', [dict(order=3), dict(manifold='volume'), dict(radius=0.0)])
def test_bad_parameters_raise(kwargs):
    arguments = dict(radius=0.02) | kwargs
    with pytest.raises(ValueError):
        mls_smooth(noisy_plane(50), **arguments)


@pytest.mark.skipif(not pcl_reference.available(), reason='pcl_mls_smoothing (Debian pcl-tools) not installed')
def test_matches_pcl_moving_least_squares_on_a_noisy_sphere():
    directions = RNG.normal(size=(1500, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = directions * (0.1 + RNG.normal(0.0, 0.002, 1500))[:, None] + [0.0, 0.0, 0.6]
    ours = mls_smooth(points, radius=0.02, order=2, manifold='surface')
    theirs, _, _ = pcl_reference.pcl_mls(points, radius=0.02, order=2)
    assert theirs.shape == ours.shape
    moved = np.linalg.norm(ours - points, axis=1).mean()
    # Same method; PCL works in float32 and its details differ slightly (observed: 15 % of the motion).
    assert np.linalg.norm(ours - theirs, axis=1).mean() < 0.25 * moved
