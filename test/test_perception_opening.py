"""Opening extraction on synthetic RGB-D frames with known ground truth, and ordering over time."""
import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from garment_insertion_ros.perception import InputError, OpeningNotFound, PerceptionConfig, PerceptionPipeline
from garment_insertion_ros.perception.ordering import best_cyclic_alignment, ordered_opening, resample_closed
from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, FlatRing, Sphere, render

OPENING_RADIUS = 0.15          # metres, like a scenario scale of 0.15
BAND_HEIGHT = 0.2 * OPENING_RADIUS   # the sim ring's band width (0.2 normalised)
HEAD = Sphere((0.0, 0.0, 0.8), 0.09)


def config(**opening):
    return PerceptionConfig.from_yaml(overrides={'opening': opening} if opening else None)


def band_scene(band, grippers=True, **render_args):
    objects = [band, HEAD]
    if grippers:   # two opposite held points, like the sim's grippers (radius 0.05 normalised)
        objects += [Sphere(tuple(point), 0.05 * OPENING_RADIUS, GRIPPER_RGB) for point in band.curve(2)]
    return render(objects, **render_args)


def distance_to_curve(points, curve):
    """Per point, the distance to the nearest point of a densely sampled curve."""
    return np.linalg.norm(points[:, None] - curve[None], axis=2).min(axis=1)


def test_midline_opening_matches_the_band_centre_within_3mm():
    band = Band(centre=(0.01, -0.02, 0.55), axis=(0.15, 0.05, 1.0), semi_axes=(OPENING_RADIUS,) * 2,
                height=BAND_HEIGHT)
    frame = band_scene(band, depth_noise_std=0.001, dropout=0.01)
    result = PerceptionPipeline(config(contour='midline')).process(frame.rgb, frame.depth, frame.intrinsics)
    errors = distance_to_curve(result.opening, band.curve(3000))
    assert result.source == 'inner'
    assert result.opening.shape == (32, 3)
    assert errors.mean() < 0.003 and errors.max() < 0.008


def test_inner_contour_follows_the_far_rim_of_the_band():
    # Seen from above, the hole's contour is the band's far (lower) rim: the paper's literal choice.
    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(OPENING_RADIUS,) * 2, height=BAND_HEIGHT)
    frame = band_scene(band, depth_noise_std=0.001)
    result = PerceptionPipeline(config(contour='inner')).process(frame.rgb, frame.depth, frame.intrinsics)
    far_rim = band.curve(3000, offset=BAND_HEIGHT / 2)
    assert distance_to_curve(result.opening, far_rim).mean() < 0.006


def test_grippers_covering_the_band_do_not_split_the_opening():
    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(OPENING_RADIUS,) * 2, height=BAND_HEIGHT)
    bigger_grippers = [Sphere(tuple(point), 0.02, GRIPPER_RGB) for point in band.curve(2)]
    frame = render([band, HEAD] + bigger_grippers)
    result = PerceptionPipeline(config()).process(frame.rgb, frame.depth, frame.intrinsics)
    assert result.source == 'inner'
    assert distance_to_curve(result.opening, band.curve(3000)).mean() < 0.004
    # Without the grippers' colour (and no bridging) the ring is two arcs: only the coarser whole-ring
    # fallback is left.
    no_occluders = PerceptionConfig.from_yaml(overrides={'garment': {'occluder_hsv_ranges': []},
                                                         'opening': {'bridge_gaps_px': [3],
                                                                     'bridge_line_gaps_px': []}})
    assert PerceptionPipeline(no_occluders).process(frame.rgb, frame.depth, frame.intrinsics).source == 'ring_points'


def test_ring_broken_into_arcs_falls_back_to_its_centre_line():
    band = Band(centre=(0.0, 0.0, 0.55), axis=(0.2, 0.0, 1.0), semi_axes=(OPENING_RADIUS,) * 2, height=BAND_HEIGHT)
    frame = band_scene(band, grippers=False, depth_noise_std=0.001)
    # Two stretches of the band unseen (white background, no depth), wider than the largest dilation of
    # bridge_line_gaps_px (21 px).
    frame.rgb[:, 145:175] = 255
    frame.depth[:, 145:175] = 0.0
    result = PerceptionPipeline(config()).process(frame.rgb, frame.depth, frame.intrinsics)
    assert result.source == 'ring_points'
    errors = distance_to_curve(result.opening, band.curve(3000))
    assert errors.mean() < 0.006 and errors.max() < 0.02   # the gaps are bridged by straight chords


def test_filled_disc_falls_back_to_the_outer_contour():
    disc = FlatRing(centre=(0.0, 0.0, 0.6), axis=(0.3, 0.0, 1.0), outer=(OPENING_RADIUS,) * 2, inner=None)
    frame = render([disc])
    result = PerceptionPipeline(config()).process(frame.rgb, frame.depth, frame.intrinsics)
    rim = FlatRing(disc.centre, disc.axis, inner=disc.outer).curve(3000)
    assert result.source == 'outer'
    assert distance_to_curve(result.opening, rim).mean() < 0.004


def test_reference_fixes_the_ordering_to_the_callers_indices():
    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.16, 0.13), height=BAND_HEIGHT, angle=0.3)
    frame = band_scene(band, depth_noise_std=0.001)
    truth = band.curve(32)
    pipeline = PerceptionPipeline(config())
    pipeline.reset(reference_opening=truth[::-1])          # the caller's order runs the other way round
    opening = pipeline.process(frame.rgb, frame.depth, frame.intrinsics).opening
    assert np.mean(np.linalg.norm(opening - truth[::-1], axis=1)) < 0.008


def material_shift(opening, truth):
    """Which cyclic shift / direction of the band's own points the output follows."""
    count = len(truth)
    costs = {(shift, step): np.linalg.norm(opening - truth[(step * np.arange(count) + shift) % count], axis=1).sum()
             for shift in range(count) for step in (1, -1)}
    return min(costs, key=costs.get)


def test_ordering_stays_consistent_while_the_ring_rotates():
    pipeline = PerceptionPipeline(config())
    shifts = []
    previous = None
    spacing = 2 * np.pi * 0.145 / 32
    for frame_index in range(8):
        band = Band(centre=(0.005 * frame_index, 0.0, 0.55), axis=(0.05 * frame_index, 0.0, 1.0),
                    semi_axes=(0.16, 0.13), height=BAND_HEIGHT, angle=np.radians(4.0) * frame_index)
        frame = band_scene(band, depth_noise_std=0.001, seed=frame_index)
        opening = pipeline.process(frame.rgb, frame.depth, frame.intrinsics).opening
        shifts.append(material_shift(opening, band.curve(32)))
        if previous is not None:   # no index jump: each point moves by its true motion, not by a spacing
            assert np.linalg.norm(opening - previous, axis=1).max() < 0.75 * spacing
        previous = opening
    directions = {step for _, step in shifts}
    assert len(directions) == 1, shifts
    for (before, _), (after, _) in zip(shifts, shifts[1:]):
        assert min((after - before) % 32, (before - after) % 32) <= 1, shifts


def test_alignment_undoes_a_shift_and_a_reversal():
    rng = np.random.default_rng(3)
    angles = 2 * np.pi * np.arange(32) / 32
    previous = np.column_stack([0.16 * np.cos(angles), 0.13 * np.sin(angles), np.full(32, 0.5)])
    scrambled = np.roll(previous, 11, axis=0)[::-1] + rng.normal(0, 0.001, previous.shape)
    aligned, _ = best_cyclic_alignment(scrambled, previous)
    assert np.linalg.norm(aligned - previous, axis=1).max() < 0.005


def test_unordered_cloud_is_ordered_and_resampled_evenly():
    rng = np.random.default_rng(4)
    angles = rng.permutation(np.linspace(0, 2 * np.pi, 400, endpoint=False))
    cloud = np.column_stack([0.15 * np.cos(angles), 0.15 * np.sin(angles), np.full(400, 0.5)])
    ordered = ordered_opening(cloud, 32)
    gaps = np.linalg.norm(np.roll(ordered, -1, axis=0) - ordered, axis=1)
    assert np.allclose(gaps, 2 * np.pi * 0.15 / 32, rtol=0.02)


def test_an_occluder_in_front_of_the_inner_edge_is_not_taken_for_the_opening():
    ring = FlatRing(centre=(0.0, 0.0, 0.6), outer=(0.19, 0.19), inner=(0.15, 0.15))
    in_front = Sphere((0.095, 0.0, 0.45), 0.03)     # covers part of the ring's inner edge in the image
    frame = render([ring, in_front], 640, 480, depth_noise_std=0.0005)
    truth = ring.curve(4000)

    def errors(margin):
        cfg = config(contour='inner', occlusion_margin_m=margin)
        result = PerceptionPipeline(cfg).process(frame.rgb, frame.depth, frame.intrinsics)
        assert result.source == 'inner'
        return distance_to_curve(result.opening, truth)

    checked, unchecked = errors(0.01), errors(0.0)
    assert checked.max() < 0.007 and checked.mean() < 0.0015
    assert unchecked.max() > 2 * checked.max()     # the sphere's outline would bend the opening inwards


def test_anchors_pin_the_grasped_indices_while_the_ring_turns():
    """Rotating the ring about its axis is nearly invisible, so unanchored points slide along it;
    the grippers' positions and indices keep the grasped points where they are."""
    anchored, free = PerceptionPipeline(config()), PerceptionPipeline(config())
    held = np.array([5, 21])
    for frame_index in range(6):
        band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.15, 0.145), height=BAND_HEIGHT,
                    angle=np.radians(6.0) * frame_index)
        frame = band_scene(band, depth_noise_std=0.001, seed=frame_index)
        truth = band.curve(32)
        if frame_index == 0:
            anchored.reset(reference_opening=truth)
            free.reset(reference_opening=truth)
        with_anchors = anchored.process(frame.rgb, frame.depth, frame.intrinsics, anchors=(held, truth[held])).opening
        without = free.process(frame.rgb, frame.depth, frame.intrinsics).opening
    anchored_error = np.linalg.norm(with_anchors[held] - truth[held], axis=1)
    assert anchored_error.max() < 0.004
    assert np.linalg.norm(without[held] - truth[held], axis=1).min() > 3 * anchored_error.max()


def test_bad_anchors_are_input_errors():
    frame = band_scene(Band(centre=(0.0, 0.0, 0.55)))
    pipeline = PerceptionPipeline(config())
    for anchors in [([0, 40], np.zeros((2, 3))), ([0, 0], np.zeros((2, 3))), ([0, 16], np.full((2, 3), np.nan)),
                    ([0, 16], np.zeros((3, 3)))]:
        with pytest.raises(InputError, match='anchors'):
            pipeline.process(frame.rgb, frame.depth, frame.intrinsics, anchors=anchors)


@settings(max_examples=25, deadline=None)
@given(shift=st.integers(0, 31), reverse=st.booleans(), semi_b=st.floats(0.08, 0.15), tilt=st.floats(-0.6, 0.6),
       seed=st.integers(0, 1000))
@example(shift=0, reverse=False, semi_b=0.080078125, tilt=0.0, seed=920)   # a point slides 0.511 spacings
def test_any_shuffled_noisy_copy_of_the_previous_opening_comes_back_in_its_order(shift, reverse, semi_b, tilt, seed):
    rng = np.random.default_rng(seed)
    band = Band(centre=(0.02, -0.01, 0.6), axis=(np.sin(tilt), 0.0, np.cos(tilt)), semi_axes=(0.15, semi_b))
    previous = resample_closed(band.curve(4000), 32)   # evenly spaced, as the pipeline outputs them
    dense = np.roll(band.curve(400), 12 * shift, axis=0)
    dense = dense[::-1] if reverse else dense
    cloud = rng.permutation(dense + rng.normal(0.0, 0.0005, dense.shape))
    ordered = ordered_opening(cloud, 32, previous)
    # In its order: of every cyclic shift of the previous opening, either way round, the unshifted one fits
    # best (a point-by-point nearest test is wrong here: a point may slide past half a spacing, see below) ...
    candidates = [np.roll(p, k, axis=0) for p in (previous, previous[::-1]) for k in range(32)]
    fits = [np.linalg.norm(ordered - c, axis=1).sum() for c in candidates]
    assert int(np.argmin(fits)) == 0
    # ... and close to it: re-spacing the noisy curve evenly slides points along it by up to about half a
    # spacing (measured 0.503 x at semi_b 0.08, seed 272; 0.511 x at seed 920), so half a spacing exactly
    # was too tight a bound.
    spacing = np.linalg.norm(np.roll(previous, -1, axis=0) - previous, axis=1).min()
    assert np.linalg.norm(ordered - previous, axis=1).max() < 0.6 * spacing


def test_searching_only_the_garment_window_gives_the_same_opening():
    band = Band(centre=(0.03, 0.02, 0.55), axis=(0.2, 0.1, 1.0), semi_axes=(0.1, 0.08), height=BAND_HEIGHT)
    frame = band_scene(band, depth_noise_std=0.001, dropout=0.01)
    whole = PerceptionConfig.from_yaml(overrides={'garment': {'roi_margin_px': 10_000}})
    full = PerceptionPipeline(whole).process(frame.rgb, frame.depth, frame.intrinsics).opening
    windowed = PerceptionPipeline(config()).process(frame.rgb, frame.depth, frame.intrinsics).opening
    assert np.allclose(full, windowed, atol=1e-9)


def test_a_thin_broken_line_is_bridged_by_dilation_not_by_closing():
    """Issue #6: a ring seen along its axis is a line about a pixel thin with breaks. A closing cannot
    bridge a break in a line thinner than its kernel; a dilation can, and the contours it gives are
    mapped back onto the line's own pixels."""
    import cv2
    from garment_insertion_ros.perception.opening import find_opening_contours
    mask = np.zeros((120, 160), np.uint8)
    cv2.circle(mask, (80, 60), 40, 1, 1)
    for angle in np.radians([10, 100, 200, 290]):   # four 3-4 px breaks
        u, v = int(round(80 + 40 * np.cos(angle))), int(round(60 + 40 * np.sin(angle)))
        mask[v - 2:v + 2, u - 2:u + 2] = 0
    mask = mask > 0
    # Closed, the arcs still have next to no area: without dilations only the broken-ring fallback is left
    # (its pixels averaged per sector), no hole.
    closed_only = find_opening_contours(mask, config(bridge_line_gaps_px=[]).opening)
    assert closed_only.broken_ring and closed_only.hole is None
    with pytest.raises(OpeningNotFound):   # and too few pixels for that: nothing
        find_opening_contours(mask, config(bridge_line_gaps_px=[], min_line_pixels=100_000).opening)
    contours = find_opening_contours(mask, config().opening)
    assert contours.hole is not None and contours.dilation_px > 0
    assert mask[contours.hole[:, 1], contours.hole[:, 0]].all()
    radii = np.hypot(contours.hole[:, 0] - 80, contours.hole[:, 1] - 60)
    assert np.abs(radii - 40).max() <= 1.5


def test_the_band_another_camera_sees_fills_the_stretch_this_one_does_not():
    """A third of the band hidden from the camera (under the body's widest section, seen from above): the
    centre line bridges it with a chord; the band pixels of a camera that sees it, passed as
    ``extra_band_points``, put the opening back on the band."""
    band = Band(centre=(0.0, 0.0, 0.55), axis=(0.2, 0.0, 1.0), semi_axes=(OPENING_RADIUS,) * 2, height=BAND_HEIGHT)
    seen_whole = band_scene(band, grippers=False, depth_noise_std=0.001)
    hidden = band_scene(band, grippers=False, depth_noise_std=0.001, seed=1)
    hidden.rgb[:, 200:] = 255
    hidden.depth[:, 200:] = 0.0
    pipeline = PerceptionPipeline(config())
    alone = pipeline.process(hidden.rgb, hidden.depth, hidden.intrinsics)
    other_view = PerceptionPipeline(config()).band_points(seen_whole.rgb, seen_whole.depth, seen_whole.intrinsics)
    assert distance_to_curve(other_view, band.curve(3000)).max() < BAND_HEIGHT
    both = PerceptionPipeline(config()).process(hidden.rgb, hidden.depth, hidden.intrinsics,
                                                extra_band_points=other_view)
    assert alone.source == both.source == 'ring_points'
    curve = band.curve(3000)
    assert distance_to_curve(alone.opening, curve).max() > 0.03, 'the hidden stretch is bridged by a chord'
    assert distance_to_curve(both.opening, curve).max() < 0.01


def test_band_points_leave_the_tracker_alone_and_bad_extra_points_are_input_errors():
    band = Band(centre=(0.0, 0.0, 0.55), semi_axes=(OPENING_RADIUS,) * 2, height=BAND_HEIGHT)
    frame = band_scene(band)
    pipeline = PerceptionPipeline(config())
    pipeline.band_points(frame.rgb, frame.depth, frame.intrinsics)
    assert pipeline.tracker.previous is None
    for bad in (np.zeros((4, 2)), np.full((3, 3), np.nan)):
        with pytest.raises(InputError, match='extra_band_points'):
            pipeline.process(frame.rgb, frame.depth, frame.intrinsics, extra_band_points=bad)
