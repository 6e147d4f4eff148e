"""Body tracking (perception/body_tracking.py): the captured body followed over rendered frames of a moving
body, and every way a frame fails closed."""
import numpy as np
import pytest

from garment_insertion_ros.perception.body_tracking import (
    HIGH_RMSE, JUMP, LOW_FITNESS, NOT_CAPTURED, STALE_FRAME, TOO_FEW_POINTS, BodyTracker, BodyTrackingConfig,
    body_surface_points, rotation_matrix)
from garment_insertion_ros.perception.body_tracking_bench import run_episode, summarise
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.errors import InputError


def dome(count=3000, seed=0):
    """The upper half of a head-sized ellipsoid seen from a camera 0.7 m above (camera frame, metres)."""
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(count * 3, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    direction = direction[direction[:, 2] < -0.2][:count]          # the half facing the camera (-z)
    return direction * [0.10, 0.08, 0.12] + [0.0, 0.0, 0.7]


def moved(points, rotation_vector=(0, 0, 0), translation=(0, 0, 0), centre=(0.0, 0.0, 0.7)):
    rotation = rotation_matrix(rotation_vector)
    centre = np.asarray(centre)
    return (points - centre) @ rotation.T + centre + np.asarray(translation)


def noisy(points, seed, sigma=0.001):
    return points + np.random.default_rng(seed).normal(0, sigma, points.shape)


@pytest.fixture
def tracker():
    tracker = BodyTracker()
    surface = dome()
    tracker.capture(noisy(surface, 1), surface[::10], 0.0)
    return tracker


# ---- rendered frames of moving bodies ------------------------------------------------------------------------
@pytest.mark.parametrize('scene, profile, speed', [('gown_head', 'step_back', 0.1), ('gown_head', 'turn', 0.5),
                                                   ('jacket_hand', 'withdraw', 0.1), ('gown_head', 'nod', 0.3)])
def test_a_moving_body_is_tracked_on_the_simulated_camera(scene, profile, speed):
    records = run_episode(scene, profile, speed=speed, frames=16, lower_frames=8,
                          motion_params={'start_s': 0.2})
    summary = summarise(records)
    print(scene, profile, summary)
    moved_mm = summary['true_shift_mm_max']
    turned = summary['true_angle_deg_max']
    assert moved_mm > 30 or turned > 10, 'the body must really have moved in this episode'
    assert summary['tracked'] >= 13, summary['failures']
    assert summary['error_mm']['median'] < 4.0 and summary['error_mm']['max'] < 10.0
    assert summary['error_deg']['median'] < 3.0 and summary['error_deg']['max'] < 6.0


def test_body_surface_points_are_the_bodys_own_pixels():
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.world import SEG_BODY
    env = InsertionEnv('gown_head')
    try:
        env.reset(0)
        env.move_grippers(env.gripper_positions() + [0, 0, -1.2])      # the band across the head
        frame = env.render()
    finally:
        env.close()
    config = PerceptionConfig.from_yaml()
    points = body_surface_points(frame.rgb, frame.depth, frame.intrinsics, config)
    truth = frame.segmentation == SEG_BODY
    from_truth = body_surface_points(frame.rgb, frame.depth, frame.intrinsics, config, mask=truth)
    assert len(points) > 1000
    assert abs(len(points) - len(from_truth)) < 0.05 * len(from_truth)
    with pytest.raises(InputError, match='mask'):
        body_surface_points(frame.rgb, frame.depth, frame.intrinsics, config, mask=truth[:10])


# ---- the core on synthetic clouds ------------------------------------------------------------------------------
def test_the_pose_moves_the_captured_cloud_and_the_velocity_is_measured(tracker):
    surface = dome()
    speed = np.array([0.2, 0.0, 0.05])                 # m/s: 2 cm per frame at 10 Hz
    for index in range(1, 11):
        t = 0.1 * index
        result = tracker.track(noisy(moved(surface, (0, 0, 0.3 * t), speed * t), 10 + index), t)
        assert result.ok, (index, result.status, result.detail)
    truth = moved(surface[::10], (0, 0, 0.3), speed * 1.0)
    assert np.abs(result.body - truth).max() < 0.004
    np.testing.assert_allclose(result.body, surface[::10] @ result.pose[:3, :3].T + result.pose[:3, 3])
    assert np.linalg.norm(result.linear_velocity - (speed + np.cross([0, 0, 0.3], tracker.centroid - [0, 0, 0.7])
                                                     )) < 0.03
    assert result.angular_velocity[2] == pytest.approx(0.3, abs=0.05)
    assert result.status == 'tracking' and result.summary()['speed_mps'] > 0.15


def test_a_frame_with_too_few_body_points_fails_closed_and_changes_nothing(tracker):
    before = tracker.pose.copy()
    result = tracker.track(dome()[:20], 0.1)
    assert not result.ok and result.status == TOO_FEW_POINTS and result.body is None
    np.testing.assert_array_equal(tracker.pose, before)
    assert tracker.stamp_s == 0.0
    assert tracker.track(noisy(dome(), 3), 0.2).ok, 'the next good frame is tracked again'


def test_a_jump_faster_than_the_bound_fails_closed(tracker):
    far = noisy(moved(dome(), translation=(0.02, 0.0, 0.0)), 4)
    result = BodyTracker(BodyTrackingConfig(max_speed_mps=0.1))
    result.capture(noisy(dome(), 1), dome()[::10], 0.0)
    jump = result.track(far, 0.1)                       # 2 cm in 0.1 s = 0.2 m/s
    assert not jump.ok and jump.status == JUMP and 'faster than' in jump.detail and jump.body is None
    assert result.track(far, 0.3).ok, '2 cm in 0.3 s is within the bound'


def test_registrations_out_of_bounds_fail_closed(tracker):
    other = np.random.default_rng(5).uniform([-0.1, -0.1, 0.6], [0.1, 0.1, 0.8], (2000, 3))   # not the body
    result = tracker.track(other, 0.1)
    assert not result.ok and result.status in (LOW_FITNESS, HIGH_RMSE) and result.body is None
    strict = BodyTracker(BodyTrackingConfig(max_rmse_m=0.0005))
    strict.capture(noisy(dome(), 1), dome()[::10], 0.0)
    rough = strict.track(noisy(dome(), 6, sigma=0.004), 0.1)
    assert not rough.ok and rough.status in (HIGH_RMSE, LOW_FITNESS)


def test_stale_and_uncaptured_frames_fail_closed(tracker):
    assert tracker.track(dome(), 0.0).status == STALE_FRAME
    fresh = BodyTracker()
    result = fresh.track(dome(), 1.0)
    assert not result.ok and result.status == NOT_CAPTURED
    with pytest.raises(InputError, match='surface points at capture'):
        fresh.capture(dome()[:10], dome(), 0.0)
    with pytest.raises(InputError, match='finite'):
        fresh.capture(dome(), np.full((5, 3), np.nan), 0.0)


def test_the_model_grows_by_what_the_garment_hid_at_capture():
    surface = dome(4000)
    hidden = surface[:, 0] > 0.03                       # a band of the dome covered at capture
    tracker = BodyTracker()
    tracker.capture(noisy(surface[~hidden], 1), surface[::10], 0.0)
    size = len(tracker.model.points)
    result = tracker.track(noisy(surface, 2), 0.1)
    assert result.ok and len(tracker.model.points) > size and tracker.model_growths == 1


def test_bad_configs_are_refused():
    with pytest.raises(InputError):
        BodyTrackingConfig(voxel_size_m=0.0)
    with pytest.raises(InputError):
        BodyTrackingConfig(correspondence_m=(0.03,), iterations=(10, 10))
    with pytest.raises(InputError):
        BodyTrackingConfig(min_fitness=1.5)
