"""Perception on what a real camera delivers (issue #16): realistic frames (perception/sim_frames.py,
synthetic.py with an artefact level) with mixed (flying) depth pixels on the band's edge, a floor 2 m
behind, skin-toned bodies, garments of any colour. Each test reproduces a failure of the perception core
that was tuned to the project's own clean renderer, and shows it fixed: no gross frame, no spike, a body
cloud on the body, any garment colour learned from one frame."""
import numpy as np
import pytest

from garment_insertion_ros.perception import OpeningNotFound, PerceptionConfig, PerceptionPipeline, transform_points
from garment_insertion_ros.perception.appearance import SKIN_TONES
from garment_insertion_ros.perception.continuity import check_ring, remove_ring_outliers
from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, Sphere, render

env_module = pytest.importorskip('garment_insertion_ros.sim.env')
from garment_insertion_ros.perception.accuracy import dense_body_surface, nearest_points, visible_points  # noqa: E402
from garment_insertion_ros.perception.sim_frames import compose, fine_render  # noqa: E402

GROSS_M = 0.03


def densify_closed(points, per_segment=50):
    following = np.roll(points, -1, axis=0)
    steps = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    return (points[:, None] + steps * (following - points)[:, None]).reshape(-1, 3)


def curve_error(opening, truth):
    return np.linalg.norm(opening[:, None] - densify_closed(truth)[None], axis=2).min(axis=1)


def episode(scene, seed, steps, looks=('red',), level='realistic'):
    """[(step, {look: frame}, true opening, grippers (camera), fine render, anchors)] of an episode whose
    grippers step along the task axis (the opening goes down onto the body)."""
    env = env_module.InsertionEnv(scene)
    frames = []
    try:
        env.reset(seed)
        axis_step = np.asarray(env.scene.task.axis_direction, float) * env.scene.task.delta
        for step in range(steps):
            if step:
                env.move_grippers(env.gripper_positions() + axis_step)
            fine = fine_render(env)
            camera_T_world = np.linalg.inv(fine.world_T_camera)
            scale = env.scene.scale
            truth = transform_points(env.opening_points() * scale, camera_T_world)
            grippers = transform_points(env.gripper_positions() * scale, camera_T_world)
            shown = {look: compose(fine, level, look, SKIN_TONES[seed % 3], np.random.default_rng([seed, step]))
                     for look in looks}
            frames.append((step, shown, truth, grippers, fine, (env.gripper_indices, grippers)))
        surface = transform_points(dense_body_surface(env.scene.body, 40000) * env.scene.scale,
                                   np.linalg.inv(frames[0][4].world_T_camera))
    finally:
        env.close()
    return frames, surface


@pytest.fixture(scope='module')
def gown_frames():
    return episode('gown_head', 1, 5, looks=('red', 'blue', 'striped'))


@pytest.fixture(scope='module')
def jacket_frames():
    return episode('jacket_hand', 0, 4)


@pytest.mark.parametrize('frames_name', ['gown_frames', 'jacket_frames'])
def test_mixed_depth_pixels_on_the_band_edge_give_no_gross_frame(frames_name, request):
    """Issue #16: 8 of 40 frames were 0.2-0.35 m off (worst point 1.6 m): the band's edge pixels carry the
    floor's depth and the fixed depth range kept them. Measured here: 3-5 mm per frame."""
    frames, _ = request.getfixturevalue(frames_name)
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    for step, shown, truth, _, _, anchors in frames:
        opening = pipeline.process(shown['red'].rgb, shown['red'].depth, shown['red'].intrinsics, anchors=anchors).opening
        errors = curve_error(opening, truth)
        assert errors.mean() < 0.008 and errors.max() < GROSS_M, (step, errors.mean(), errors.max())


def test_the_grasped_points_keep_their_indices_on_realistic_frames(gown_frames):
    """The ordering did reverse in the gross frames; anchored to the grippers it stays put."""
    frames, _ = gown_frames
    pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
    for step, shown, truth, grippers, _, anchors in frames:
        frame = shown['red']
        opening = pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors).opening
        assert np.linalg.norm(opening[anchors[0]] - grippers, axis=1).max() < 0.015, step
        # Both ways round the ring from a grasped point: the same side as the first frame's.
        if step == 0:
            first_side = np.sign(np.cross(opening[anchors[0][0] + 1] - opening[anchors[0][0]],
                                          grippers[1] - grippers[0])[2])
        side = np.sign(np.cross(opening[anchors[0][0] + 1] - opening[anchors[0][0]], grippers[1] - grippers[0])[2])
        assert side == first_side, step


def test_body_cloud_lies_on_the_body_where_the_camera_sees_it(gown_frames, jacket_frames):
    """Issue #16: the body cloud was 16-19 mm (p90 40-49 mm) off the surface, with garment-edge pixels up to
    6 cm above the head's top. Measured here: mean 2-5 mm, p90 3-14 mm; nothing above the head."""
    for frames, surface in (gown_frames, jacket_frames):
        _, shown, _, _, fine, _ = frames[0]
        body = PerceptionPipeline(PerceptionConfig.from_yaml()).capture_body(
            shown['red'].rgb, shown['red'].depth, shown['red'].intrinsics)
        nearest, error = nearest_points(body, surface)
        seen = visible_points(surface, fine)[nearest]
        assert seen.sum() > 20
        assert error[seen].mean() < 0.008 and np.percentile(error[seen], 90) < 0.015
        visible_surface = surface[visible_points(surface, fine)]
        assert body[:, 2].min() > visible_surface[:, 2].min() - 0.01     # no garment pixel in front of the body


def test_a_blue_garment_is_learned_from_one_frame_then_found_like_the_red_one(gown_frames):
    """Issue #16: a blue garment with the default config gave no_garment_pixels on every frame and the
    colour was settable only in a perception YAML. The colour is learned from the pixels around the
    grippers; striped (blue and white) garments give two ranges."""
    frames, _ = gown_frames
    for look, colours in (('blue', 1), ('striped', 2)):
        pipeline = PerceptionPipeline(PerceptionConfig.from_yaml())
        first = frames[0][1][look]
        with pytest.raises(OpeningNotFound):
            pipeline.process(first.rgb, first.depth, first.intrinsics, anchors=frames[0][5])
        learned = pipeline.calibrate_garment(first.rgb, first.depth, first.intrinsics, frames[0][3])
        assert len(learned.ranges) == colours, learned
        for step, shown, truth, _, _, anchors in frames:
            frame = shown[look]
            opening = pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors).opening
            assert curve_error(opening, truth).mean() < 0.008, (look, step)


def test_the_garment_depth_gate_comes_from_the_grippers_not_a_fixed_range():
    """A garment-coloured thing on the floor 2 m away is not part of the garment held 0.55 m away (the
    old fixed 0.05-5 m range took it in and found two blobs); without the grippers the gate comes from
    the garment's own depths."""
    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.13, 0.13), height=0.03, look='red')
    head = Sphere((0.0, 0.0, 0.75), 0.09, SKIN_TONES[0], skin=True)
    litter = Sphere((0.45, 0.3, 1.9), 0.12, (217, 38, 26))           # a red cushion on the floor
    grippers = band.curve(2)
    frame = render([band, head, litter] + [Sphere(tuple(p), 0.0075, GRIPPER_RGB) for p in grippers],
                   level='realistic', seed=2)
    for held_at in ({}, {'grippers': grippers}):
        opening = PerceptionPipeline(PerceptionConfig.from_yaml()).process(
            frame.rgb, frame.depth, frame.intrinsics, **held_at).opening
        assert curve_error(opening, band.curve(400)).max() < 0.012


def test_a_spike_around_the_ring_is_dropped_or_the_frame_refused():
    config = PerceptionConfig.from_yaml().opening
    angles = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    ring = np.column_stack([0.13 * np.cos(angles), 0.13 * np.sin(angles), np.full(300, 0.6)])
    spiked = ring.copy()
    spiked[40:43, 2] = 1.6                                            # three mixed pixels with the floor's depth
    cleaned = remove_ring_outliers(spiked, config)
    assert len(cleaned) == 297 and cleaned[:, 2].max() < 0.61
    angles = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    ordered = np.column_stack([0.13 * np.cos(angles), 0.13 * np.sin(angles), np.full(32, 0.6)])
    assert np.array_equal(check_ring(ordered, config), ordered)       # a smooth ring passes unchanged
    ordered[7] += [0.0, 0.0, 1.0]                                     # one point 1 m off: re-interpolated
    repaired = check_ring(ordered, config)
    assert np.linalg.norm(repaired[7] - (ordered[6] + ordered[8]) / 2) < 1e-9
    assert np.array_equal(np.delete(repaired, 7, axis=0), np.delete(ordered, 7, axis=0))
    ordered[8:12] += [0.0, 0.0, 1.0]                                  # a run of spikes: the frame is refused
    with pytest.raises(OpeningNotFound) as refused:
        check_ring(ordered, config)
    assert refused.value.reason == 'discontinuous'
