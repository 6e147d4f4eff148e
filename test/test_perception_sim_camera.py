"""The pipeline on the simulator's own camera (InsertionEnv.render(), the contract it is measured on):
the opening within a few millimetres of the sim's ground truth, the body where the sim's body is."""
import numpy as np
import pytest

from garment_insertion_ros.perception import PerceptionConfig, PerceptionPipeline, transform_points
from garment_insertion_ros.perception.bench import sim_episode_frames

env_module = pytest.importorskip('garment_insertion_ros.sim.env')


@pytest.fixture(scope='module')
def scarf_frame():
    env = env_module.InsertionEnv('scarf_head')
    try:
        env.reset(0)
        frame = env.render()
        camera_T_world = np.linalg.inv(frame.world_T_camera)
        scale = env.scene.scale
        yield (frame, transform_points(env.opening_points() * scale, camera_T_world),
               transform_points(env.body_points() * scale, camera_T_world),
               (env.gripper_indices, transform_points(env.gripper_positions() * scale, camera_T_world)))
    finally:
        env.close()


def densify_closed(points, per_segment=50):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def test_opening_from_the_sim_camera_matches_its_ground_truth(scarf_frame):
    frame, truth, _, anchors = scarf_frame
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    pipeline.reset(reference_opening=truth)
    result = pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors)
    to_curve = np.linalg.norm(result.opening[:, None] - densify_closed(truth)[None], axis=2).min(axis=1)
    assert result.opening.shape == truth.shape
    assert to_curve.mean() < 0.005                                          # measured: 2.5 mm at 0.085 m scale
    assert np.linalg.norm(result.opening - truth, axis=1).mean() < 0.010    # index-wise, anchored
    assert np.linalg.norm(result.opening[anchors[0]] - anchors[1], axis=1).max() < 0.010   # measured: 6 mm


def test_body_from_the_sim_camera_lies_on_the_sim_body(scarf_frame):
    frame, _, body_truth, _ = scarf_frame
    body = PerceptionPipeline(PerceptionConfig.from_yaml()).capture_body(frame.rgb, frame.depth, frame.intrinsics)
    # Silhouette extruded away from the camera vs the true surface: close, not exact.
    near_truth = np.linalg.norm(body[:, None] - body_truth[None], axis=2).min(axis=1)
    assert np.median(near_truth) < 0.025
    assert body[:, 2].min() == pytest.approx(body_truth[:, 2].min(), abs=0.02)   # the skull's top


def hand_frames(scene_name, seeds=3, steps=3):
    """(step, frame, true opening, anchors) over short episodes on a hand scene: the ring upright between
    the camera and the hand, seen nearly along its axis, so its band is a line about a pixel thin with
    breaks in it; the grippers step along the task axis as in ``bench perception --scene``."""
    env = env_module.InsertionEnv(scene_name)
    try:
        return list(sim_episode_frames(env, seeds, steps))
    finally:
        env.close()


@pytest.mark.parametrize('scene_name', ['sleeve_hand', 'jacket_hand'])
def test_hand_scene_opening_comes_from_the_inner_contour(scene_name):
    """Issue #6: the thin broken line is bridged by dilation (a closing cannot bridge it), so the
    opening comes from its inner contour, not the whole-ring fallback. Measured on these 9 frames
    (anchored, index-wise): 2.7-4.4 mm per frame, mean 3.1 mm on both scenes; the fallback gave
    5.8-24 mm, mean 9.8 (sleeve) and 12.5 mm (jacket)."""
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    errors = []
    for index, frame, truth, anchors in hand_frames(scene_name):
        if index == 0:
            pipeline.reset(reference_opening=truth)
        result = pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors)
        assert result.source == 'inner'
        errors.append(np.linalg.norm(result.opening - truth, axis=1).mean())
    assert max(errors) < 0.008
    assert np.mean(errors) < 0.006
