"""The realistic test and bench frames (perception/sensor.py, synthetic.py with a level, sim_frames.py) show
what a RealSense-class camera delivers: anti-aliased colour, mixed (flying) depth at discontinuities,
depth noise growing with z, dropout, a background, textured garments of any look, skin-toned bodies."""
import numpy as np
import pytest

from garment_insertion_ros.perception.appearance import GARMENT_LOOKS, SKIN_TONES, GarmentLook
from garment_insertion_ros.perception.sensor import LEVELS, capture
from garment_insertion_ros.perception.synthetic import GRIPPER_RGB, Band, Sphere, render

BAND = Band(centre=(0.0, 0.0, 0.55), semi_axes=(0.15, 0.15), height=0.03, look='red')
HEAD = Sphere((0.0, 0.0, 0.8), 0.09, SKIN_TONES[0], skin=True)


@pytest.fixture(scope='module')
def frames():
    objects = [BAND, HEAD] + [Sphere(tuple(p), 0.0075, GRIPPER_RGB) for p in BAND.curve(2)]
    return {level: render(objects, 160, 120, level=level, seed=3) for level in LEVELS}


def test_colour_edges_are_anti_aliased(frames):
    clean = frames['clean']
    band = clean.labels == 0
    # A pure garment pixel is (217, 38, 26) x shading; edge pixels mix it with the floor's beige.
    green_over_red = clean.rgb[..., 1].astype(float) / np.maximum(clean.rgb[..., 0], 1)
    mixed = band & (green_over_red > 0.3) & (green_over_red < 0.85)
    assert mixed.sum() > 0.05 * band.sum()


def test_clean_depth_has_no_mixed_pixels_realistic_and_harsh_have_them(frames):
    def off_band_share(frame):
        band = (frame.labels == 0) & (frame.depth > 0)
        return float(np.mean(np.abs(frame.depth[band] - 0.55) > 0.05))
    assert off_band_share(frames['clean']) == 0.0
    # Some of the band's pixels carry a depth between the band and the floor 2 m away: the issue's
    # 2-6 % of the garment pixels.
    assert 0.02 < off_band_share(frames['realistic']) < off_band_share(frames['harsh'])


def test_background_floor_and_dropout(frames):
    for level, frame in frames.items():
        background = (frame.labels == -1) & (frame.depth > 0)
        assert background.mean() > 0.5 and np.median(frame.depth[background]) > 1.9
        dropped = np.mean(frame.depth == 0)
        assert dropped < 0.001 if level == 'clean' else dropped > LEVELS[level].dropout * 0.8


def test_depth_noise_grows_with_the_square_of_the_depth():
    rng = np.random.default_rng(0)
    k = LEVELS['realistic'].supersample
    for z in (0.6, 1.8):
        depth = np.full((60 * k, 80 * k), z)
        images = capture(np.zeros(depth.shape + (3,)), depth, np.zeros(depth.shape, int), 'realistic', rng)
        measured = images.depth[images.depth > 0].std()
        expected = LEVELS['realistic'].depth_noise_at_1m * z ** 2
        assert measured == pytest.approx(expected, rel=0.2)


def test_looks_follow_the_cloth_coordinates():
    stripes = GARMENT_LOOKS['striped']
    u = np.linspace(0, 1, 4 * stripes.stripes, endpoint=False) + 0.5 / (4 * stripes.stripes)
    colours = stripes.albedo(u, np.full(len(u), 0.5))
    assert len({tuple(c) for c in colours}) == 2            # two colours ...
    assert np.sum(np.any(np.diff(colours, axis=0) != 0, axis=1)) == 2 * stripes.stripes - 1   # ... alternating
    two_tone = GARMENT_LOOKS['two_tone'].albedo(np.array([0.1, 0.4, 0.6, 0.9]), np.full(4, 0.5))
    assert np.array_equal(two_tone[0], two_tone[1]) and not np.array_equal(two_tone[1], two_tone[2])
    woven = GarmentLook('plain', ((100, 100, 100),)).albedo(np.linspace(0, 1, 500), np.full(500, 0.3), 0.1)
    assert 0.02 < woven.std() / 100 < 0.1


def test_sim_scene_frames_have_the_look_the_background_and_skin():
    env_module = pytest.importorskip('garment_insertion_ros.sim.env')
    from garment_insertion_ros.perception.segmentation import to_hsv
    from garment_insertion_ros.perception.sim_frames import render_realistic
    from garment_insertion_ros.sim.world import SEG_BACKGROUND, SEG_BODY, SEG_GARMENT
    env = env_module.InsertionEnv('gown_head')
    try:
        env.reset(0)
        frame = render_realistic(env, 'realistic', 'blue', SKIN_TONES[1], np.random.default_rng(0))
        plain = env.render()
    finally:
        env.close()
    assert frame.rgb.shape == plain.rgb.shape and frame.depth.shape == plain.depth.shape
    assert frame.intrinsics == plain.intrinsics and np.allclose(frame.world_T_camera, plain.world_T_camera)
    hsv = to_hsv(frame.rgb)
    garment = frame.segmentation == SEG_GARMENT
    assert abs(np.median(hsv[garment][:, 0]) - 113) < 6          # blue (OpenCV hue of (40, 80, 200))
    body_hue = np.median(hsv[frame.segmentation == SEG_BODY][:, 0])
    assert 8 <= body_hue <= 16                                    # skin, not the sim's blue
    background = (frame.segmentation == SEG_BACKGROUND) & (frame.depth > 0)
    assert np.median(frame.depth[background]) > 1.9
    # The body's own depth matches the noise-free render where both are away from edges.
    inner = (frame.segmentation == SEG_BODY) & (plain.segmentation == SEG_BODY) & (frame.depth > 0) & (plain.depth > 0)
    assert np.median(np.abs(frame.depth[inner] - plain.depth[inner])) < 0.003
