"""Bad input and unusable frames raise the documented exceptions (the node turns them into rate-limited
errors); a failed frame leaves the tracker's ordering untouched."""
import numpy as np
import pytest

from garment_insertion_ros.perception import (InputError, Intrinsics, OpeningNotFound, PerceptionConfig,
                                              PerceptionError, PerceptionPipeline)
from garment_insertion_ros.perception.synthetic import Band, FlatRing, Sphere, render


@pytest.fixture(scope='module')
def good_frame():
    return render([Band(centre=(0.0, 0.0, 0.55)), Sphere((0.0, 0.0, 0.8), 0.09)])


def pipeline():
    return PerceptionPipeline(PerceptionConfig.from_yaml())


def test_no_garment_in_view():
    frame = render([Sphere((0.0, 0.0, 0.8), 0.09)])
    with pytest.raises(OpeningNotFound) as caught:
        pipeline().process(frame.rgb, frame.depth, frame.intrinsics)
    assert caught.value.reason == 'no_garment_pixels'


def test_only_specks_of_garment_colour():
    frame = render([Sphere((0.0, 0.0, 0.8), 0.09)])
    frame.rgb[100:103, 100:103] = (217, 38, 26)   # 9 px, below min_contour_area_px
    with pytest.raises(OpeningNotFound) as caught:
        pipeline().process(frame.rgb, frame.depth, frame.intrinsics)
    assert caught.value.reason == 'no_contour'


def test_two_rings_are_ambiguous():
    frame = render([FlatRing(centre=(-0.12, 0.0, 0.6), outer=(0.08, 0.08), inner=(0.06, 0.06)),
                    FlatRing(centre=(0.12, 0.0, 0.6), outer=(0.08, 0.08), inner=(0.06, 0.06))])
    with pytest.raises(OpeningNotFound) as caught:
        pipeline().process(frame.rgb, frame.depth, frame.intrinsics)
    assert caught.value.reason == 'several_contours' and '2 garment blobs' in str(caught.value)


def test_two_holes_are_ambiguous():
    frame = render([FlatRing(centre=(0.0, 0.0, 0.6), outer=(0.2, 0.12), inner=None)])   # a filled disc
    frame.rgb[100:140, 110:150] = 0      # ... with two cut-outs of the same size
    frame.rgb[100:140, 170:210] = 0
    with pytest.raises(OpeningNotFound) as caught:
        pipeline().process(frame.rgb, frame.depth, frame.intrinsics)
    assert caught.value.reason == 'several_holes'


def test_colour_and_depth_sizes_differ(good_frame):
    with pytest.raises(InputError, match='sizes differ'):
        pipeline().process(good_frame.rgb[:, :-2], good_frame.depth, good_frame.intrinsics)


def test_intrinsics_for_another_resolution(good_frame):
    other = Intrinsics(300, 300, 319.5, 239.5, 640, 480)
    with pytest.raises(InputError, match='intrinsics are for 640x480'):
        pipeline().process(good_frame.rgb, good_frame.depth, other)


@pytest.mark.parametrize('fill', [np.nan, 0.0, np.inf])
def test_depth_without_a_valid_pixel(good_frame, fill):
    depth = np.full_like(good_frame.depth, fill)
    with pytest.raises(InputError, match='no valid pixel'):
        pipeline().process(good_frame.rgb, depth, good_frame.intrinsics)


@pytest.mark.parametrize('rgb, depth, match', [
    (lambda f: f.rgb.astype(np.float32), lambda f: f.depth, 'rgb must be uint8'),
    (lambda f: f.rgb[..., 0], lambda f: f.depth, r'rgb must be \(H, W, 3\)'),
    (lambda f: f.rgb, lambda f: (f.depth * 1000).astype(np.uint16), 'float32/float64 metres'),
    (lambda f: f.rgb, lambda f: f.depth[..., None], r'depth must be \(H, W\)'),
    (lambda f: f.rgb.tolist(), lambda f: f.depth, 'numpy array'),
])
def test_wrong_dtypes_and_shapes(good_frame, rgb, depth, match):
    with pytest.raises(InputError, match=match):
        pipeline().process(rgb(good_frame), depth(good_frame), good_frame.intrinsics)


@pytest.mark.parametrize('intrinsics', [(300, 300, 160, 120, 320), (float('nan'), 300, 160, 120, 320, 240),
                                        (0, 300, 160, 120, 320, 240), {'fx': 300}])
def test_bad_intrinsics(good_frame, intrinsics):
    with pytest.raises(InputError):
        pipeline().process(good_frame.rgb, good_frame.depth, intrinsics)


def test_input_errors_are_value_errors_and_all_are_perception_errors():
    assert issubclass(InputError, ValueError)
    assert issubclass(InputError, PerceptionError) and issubclass(OpeningNotFound, PerceptionError)


def test_failed_frame_keeps_the_previous_ordering(good_frame):
    tracker_pipeline = pipeline()
    first = tracker_pipeline.process(good_frame.rgb, good_frame.depth, good_frame.intrinsics).opening
    empty = render([Sphere((0.0, 0.0, 0.8), 0.09)])
    with pytest.raises(OpeningNotFound):
        tracker_pipeline.process(empty.rgb, empty.depth, empty.intrinsics)
    assert np.array_equal(tracker_pipeline.tracker.previous, first)


def test_unknown_config_keys_are_rejected():
    with pytest.raises(InputError, match='mls_radius'):
        PerceptionConfig.from_yaml(overrides={'opening': {'mls_radius': 0.02}})
    with pytest.raises(InputError, match='contour'):
        PerceptionConfig.from_yaml(overrides={'opening': {'contour': 'outer'}})


def test_garment_without_depth_is_too_few_points(good_frame):
    depth = good_frame.depth.copy()
    depth[good_frame.labels == 0] = np.nan        # the band (object 0) returned no depth at all
    with pytest.raises(OpeningNotFound) as caught:
        pipeline().process(good_frame.rgb, depth, good_frame.intrinsics)
    assert caught.value.reason == 'too_few_points'


def test_shipped_yaml_and_code_defaults_agree():
    assert PerceptionConfig.from_yaml() == PerceptionConfig()
