"""image_transport's compressed and compressedDepth CompressedImages (ros/compressed_image.py), as a robot's bags
often hold them: decoded as the transports define them, bad ones refused with the reason."""
import struct

import cv2
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage

from garment_insertion_ros.ros.buffers import to_uint8_array
from garment_insertion_ros.ros.compressed_image import (
    colour_message_to_rgb, compressed_depth_to_metres, compressed_to_rgb, depth_message_to_metres,
    metres_to_compressed_depth, rgb_to_compressed)
from garment_insertion_ros.ros.image import metres_to_depth_image, numpy_to_image


def over_the_wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def depth_scene(seed=0):
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.3, 4.0, (48, 64)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.05] = np.nan          # dropout
    return depth


def test_16uc1_compressed_depth_keeps_every_millimetre():
    depth = depth_scene()
    metres = compressed_depth_to_metres(over_the_wire(metres_to_compressed_depth(depth, '16UC1', stamp=5)))
    assert np.array_equal(np.isnan(metres), np.isnan(depth))
    valid = ~np.isnan(depth)
    assert np.abs(metres[valid] - depth[valid]).max() <= 0.0005 + 1e-6


def test_32fc1_compressed_depth_is_the_transports_inverse_depth():
    # A message written by hand as compressed_depth_image_transport writes one: header, then a 16-bit PNG
    # of v = A / z + B (defaults depth_max 10 m, depth_quantization 100); decoding gives z = A / (v - B).
    quant_a = 100.0 * 101.0
    quant_b = 1.0 - quant_a / 10.0
    values = np.array([[0, 12000], [20000, 65000]], np.uint16)
    _, png = cv2.imencode('.png', values)
    data = np.concatenate([np.frombuffer(struct.pack('<iff', 0, quant_a, quant_b), np.uint8), png.ravel()])
    msg = CompressedImage(format='32FC1; compressedDepth png', data=to_uint8_array(data))
    metres = compressed_depth_to_metres(over_the_wire(msg))
    expected = np.float32(quant_a) / (values.astype(np.float32) - np.float32(quant_b))
    assert np.isnan(metres[0, 0])
    np.testing.assert_allclose(metres.ravel()[1:], expected.ravel()[1:], rtol=1e-6)
    # and our encoder quantises as the transport does: within one step of the inverse depth, z^2 / A
    depth = depth_scene(1)
    back = compressed_depth_to_metres(metres_to_compressed_depth(depth, '32FC1'))
    valid = ~np.isnan(depth)
    assert np.all(np.abs(back[valid] - depth[valid]) <= depth[valid] ** 2 / quant_a * 1.01 + 1e-6)


def test_compressed_colour_decodes_in_rgb_order():
    rgb = np.zeros((32, 48, 3), np.uint8)
    rgb[..., 0] = 220                       # red: a BGR / RGB mix-up would make it blue
    rgb[8:24, 12:36] = (30, 160, 60)
    for image_format in ('jpeg', 'png'):
        decoded = compressed_to_rgb(over_the_wire(rgb_to_compressed(rgb, image_format)))
        assert decoded.shape == rgb.shape and decoded.dtype == np.uint8
        assert np.abs(decoded.astype(int) - rgb).mean() < (8.0 if image_format == 'jpeg' else 1e-9), image_format
        assert decoded[0, 0, 0] > 200 and decoded[0, 0, 2] < 20


def test_raw_images_still_pass_through_the_same_entry_points():
    rgb = np.random.default_rng(2).integers(0, 255, (6, 8, 3), dtype=np.uint8)
    assert np.array_equal(colour_message_to_rgb(numpy_to_image(rgb, 'rgb8')), rgb)
    depth = np.full((6, 8), 1.5, np.float32)
    assert np.array_equal(depth_message_to_metres(metres_to_depth_image(depth, '32FC1')), depth)


@pytest.mark.parametrize('mutate, match', [
    (lambda m: setattr(m, 'format', '16UC1; compressedDepth rvl'), 'rvl.*not supported'),
    (lambda m: setattr(m, 'format', '8UC3; compressedDepth png'), 'expected 16UC1'),
    (lambda m: setattr(m, 'format', 'jpeg'), 'not a compressedDepth format'),
    (lambda m: setattr(m, 'data', to_uint8_array(np.zeros(10, np.uint8))), 'no room'),
    (lambda m: setattr(m, 'data', to_uint8_array(np.concatenate([
        np.frombuffer(struct.pack('<iff', -1, 0, 0), np.uint8), np.ones(40, np.uint8)]))), 'no compression config'),
    (lambda m: setattr(m, 'data', to_uint8_array(np.concatenate([
        np.frombuffer(struct.pack('<iff', 0, 0, 0), np.uint8), np.ones(40, np.uint8)]))), '16-bit PNG'),
])
def test_a_bad_compressed_depth_image_is_refused_with_the_reason(mutate, match):
    msg = metres_to_compressed_depth(depth_scene())
    mutate(msg)
    with pytest.raises(ValueError, match=match):
        compressed_depth_to_metres(msg)


def test_a_bad_compressed_colour_image_is_refused_with_the_reason():
    with pytest.raises(ValueError, match='could not be decoded'):
        compressed_to_rgb(CompressedImage(format='jpeg', data=to_uint8_array(np.ones(100, np.uint8))))
    with pytest.raises(ValueError, match='came on the colour topic'):
        compressed_to_rgb(metres_to_compressed_depth(depth_scene()))
