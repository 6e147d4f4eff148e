"""numpy <-> sensor_msgs/Image and CameraInfo <-> intrinsics."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from garment_insertion_ros.ros.buffers import to_uint8_array
from garment_insertion_ros.ros.camera_info import Intrinsics, camera_info_to_intrinsics, intrinsics_to_camera_info
from garment_insertion_ros.ros.image import (
    ENCODINGS, depth_to_metres, image_shape, image_to_numpy, metres_to_depth_image, numpy_to_image)


def over_the_wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def _random_pixels(encoding, height, width, seed=0):
    scalar, _ = ENCODINGS[encoding]
    rng = np.random.default_rng(seed)
    shape = image_shape(encoding, height, width)
    if np.dtype(scalar).kind == 'f':
        return rng.uniform(0, 5, shape).astype(scalar)
    return rng.integers(0, np.iinfo(scalar).max, shape, dtype=scalar, endpoint=True)


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
def test_round_trip_every_encoding(encoding):
    pixels = _random_pixels(encoding, 6, 7)
    msg = over_the_wire(numpy_to_image(pixels, encoding, 'camera_color_optical_frame', stamp=42))
    assert (msg.height, msg.width, msg.encoding) == (6, 7, encoding)
    assert msg.step == 7 * pixels[0, 0].size * pixels.itemsize
    back = image_to_numpy(msg)
    assert back.dtype == pixels.dtype
    np.testing.assert_array_equal(back, pixels)


def _padded(pixels, encoding, pad_bytes, bigendian):
    """An Image with ``pad_bytes`` of junk after each row, written in the given byte order by hand."""
    wire = pixels.astype(pixels.dtype.newbyteorder('>' if bigendian else '<'))
    rows = wire.reshape(pixels.shape[0], -1).view(np.uint8)
    padded = np.concatenate([rows, np.full((rows.shape[0], pad_bytes), 0xEE, np.uint8)], axis=1)
    return Image(height=pixels.shape[0], width=pixels.shape[1], encoding=encoding, is_bigendian=int(bigendian),
                 step=padded.shape[1], data=to_uint8_array(padded))


@settings(max_examples=40, deadline=None)
@given(encoding=st.sampled_from(sorted(ENCODINGS)), height=st.integers(1, 5), width=st.integers(1, 6),
       pad_bytes=st.integers(0, 9), bigendian=st.booleans(), seed=st.integers(0, 2 ** 16))
def test_step_padding_and_byte_order_are_honoured(encoding, height, width, pad_bytes, bigendian, seed):
    pixels = _random_pixels(encoding, height, width, seed)
    msg = over_the_wire(_padded(pixels, encoding, pad_bytes, bigendian))
    back = image_to_numpy(msg)
    assert back.dtype.isnative
    np.testing.assert_array_equal(back, pixels)


def test_view_shares_memory_unless_copied():
    msg = numpy_to_image(np.zeros((2, 2), np.uint8), 'mono8')
    image_to_numpy(msg, copy=True)[0, 0] = 9
    assert msg.data[0] == 0
    image_to_numpy(msg)[0, 0] = 7
    assert msg.data[0] == 7


def test_depth_16uc1_millimetres_to_metres_with_zero_invalid():
    millimetres = np.array([[0, 1000], [1234, 65535]], dtype=np.uint16)
    metres = depth_to_metres(over_the_wire(numpy_to_image(millimetres, '16UC1')))
    assert metres.dtype == np.float32 and np.isnan(metres[0, 0])
    np.testing.assert_allclose(metres[[0, 1, 1], [1, 0, 1]], [1.0, 1.234, 65.535], rtol=1e-6)


def test_depth_32fc1_metres_with_zero_nan_and_inf_invalid():
    raw = np.array([[0.0, 0.75], [np.nan, np.inf]], dtype=np.float32)
    metres = depth_to_metres(numpy_to_image(raw, '32FC1'))
    assert metres[0, 1] == np.float32(0.75)
    assert np.isnan(metres[[0, 1, 1], [0, 0, 1]]).all()
    assert raw[0, 0] == 0.0  # the caller's array is left alone


@pytest.mark.parametrize('encoding, resolution', [('16UC1', 0.0005), ('32FC1', 0.0)])
def test_metres_to_depth_image_round_trip(encoding, resolution):
    depth = np.array([[0.3, 1.0004], [np.nan, -1.0], [2.5, 70.0]], dtype=np.float32)
    back = depth_to_metres(metres_to_depth_image(depth, encoding))
    np.testing.assert_allclose(back[[0, 0, 2], [0, 1, 0]], depth[[0, 0, 2], [0, 1, 0]], atol=resolution + 1e-7)
    assert np.isnan(back[1]).all()
    assert np.isnan(back[2, 1]) == (encoding == '16UC1')  # 70 m is beyond 16UC1's range


def test_errors_name_what_was_expected():
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422', expected one of rgb8"):
        numpy_to_image(np.zeros((2, 2), np.uint8), 'yuv422')
    with pytest.raises(ValueError, match="'rgb8' expects dtype uint8, got float32"):
        numpy_to_image(np.zeros((2, 2, 3), np.float32), 'rgb8')
    with pytest.raises(ValueError, match=r"'rgb8' expects shape \(H, W, 3\), got \(2, 2\)"):
        numpy_to_image(np.zeros((2, 2), np.uint8), 'rgb8')
    msg = numpy_to_image(np.zeros((2, 3), np.uint16), '16UC1')
    msg.data = msg.data[:-2]
    with pytest.raises(ValueError, match=r'holds 10 bytes, expected step \* height = 6 \* 2 = 12'):
        image_to_numpy(msg)
    msg = numpy_to_image(np.zeros((2, 3), np.uint16), '16UC1')
    msg.step = 5
    with pytest.raises(ValueError, match=r'step is 5, expected at least width \* channels \* bytes = 3 \* 1 \* 2 = 6'):
        image_to_numpy(msg)
    with pytest.raises(ValueError, match="'rgb8' is not a REP 118 depth encoding"):
        depth_to_metres(numpy_to_image(np.zeros((1, 1, 3), np.uint8), 'rgb8'))
    with pytest.raises(ValueError, match='unsupported image encoding'):
        image_to_numpy(Image(encoding='bayer_rggb8', height=1, width=1, step=1, data=[0]))


def test_single_channel_accepts_trailing_axis_of_one():
    msg = numpy_to_image(np.ones((2, 3, 1), np.float32), '32FC1')
    assert image_to_numpy(msg).shape == (2, 3)


# --- CameraInfo ---------------------------------------------------------------------------------

def test_camera_info_round_trip():
    intrinsics = Intrinsics(fx=615.2, fy=614.9, cx=321.5, cy=238.25, width=640, height=480,
                            distortion=(0.1, -0.2, 0.0, 0.0, 0.05))
    msg = over_the_wire(intrinsics_to_camera_info(intrinsics, 'camera_color_optical_frame', stamp=7))
    assert list(msg.k) == [615.2, 0.0, 321.5, 0.0, 614.9, 238.25, 0.0, 0.0, 1.0]
    assert list(msg.p)[:4] == [615.2, 0.0, 321.5, 0.0] and msg.header.frame_id == 'camera_color_optical_frame'
    assert camera_info_to_intrinsics(msg) == intrinsics
    np.testing.assert_array_equal(intrinsics.matrix(), np.reshape(msg.k, (3, 3)))



def test_camera_info_of_a_lens_perception_cannot_follow_is_rejected_with_the_reason():
    msg = intrinsics_to_camera_info(Intrinsics(fx=615.2, fy=614.9, cx=321.5, cy=238.25, width=640, height=480))
    msg.distortion_model, msg.d = 'inverse_brown_conrady', [0.1, -0.2, 0.0, 0.0, 0.05]
    with pytest.raises(ValueError, match='not supported.*rectify'):
        camera_info_to_intrinsics(msg)
    msg.distortion_model = 'plumb_bob'      # the model perception follows: kept for back-projection
    assert camera_info_to_intrinsics(msg).distorted

def test_intrinsics_from_sim_like_objects():
    fields = dict(fx=100.0, fy=101.0, cx=80.0, cy=60.0, width=160, height=120)
    assert Intrinsics.from_any(fields) == Intrinsics(**fields)
    assert Intrinsics.from_any(type('Frame', (), fields)()) == Intrinsics(**fields)


def test_uncalibrated_camera_info_is_rejected():
    with pytest.raises(ValueError, match='not a calibrated camera matrix'):
        camera_info_to_intrinsics(CameraInfo(width=640, height=480))
