"""numpy <-> sensor_msgs/Image for the encodings a RealSense-like RGB-D camera produces.

Depth follows REP 118: ``16UC1`` in millimetres or ``32FC1`` in metres, 0 (and NaN/inf for 32FC1)
meaning "no reading". Reading honours ``step`` (row padding) and ``is_bigendian``; writing produces
packed rows in native byte order.
"""
import sys

import numpy as np
from sensor_msgs.msg import Image

from garment_insertion_ros.ros.buffers import as_uint8_ndarray, to_uint8_array
from garment_insertion_ros.ros.header import make_header

# encoding -> (numpy scalar type, channels)
ENCODINGS = {
    'rgb8': (np.uint8, 3),
    'bgr8': (np.uint8, 3),
    'rgba8': (np.uint8, 4),
    'bgra8': (np.uint8, 4),
    'mono8': (np.uint8, 1),
    'mono16': (np.uint16, 1),
    '16UC1': (np.uint16, 1),
    '32FC1': (np.float32, 1),
}
DEPTH_ENCODINGS = ('16UC1', '32FC1')
_NATIVE_IS_BIG = sys.byteorder == 'big'


def _layout(encoding):
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(f"unsupported image encoding '{encoding}', expected one of "
                         f'{", ".join(ENCODINGS)}') from None


def image_shape(encoding, height, width):
    """numpy shape of an image: (H, W) for one channel, (H, W, C) otherwise."""
    _, channels = _layout(encoding)
    return (height, width) if channels == 1 else (height, width, channels)


def numpy_to_image(array, encoding, frame_id='', stamp=None):
    """An Image message from ``array`` ((H, W) or (H, W, C)) whose dtype and channels match ``encoding``."""
    scalar, channels = _layout(encoding)
    array = np.asarray(array)
    if array.dtype != scalar:
        raise ValueError(f"encoding '{encoding}' expects dtype {np.dtype(scalar).name}, got {array.dtype}")
    if array.ndim == 3 and channels == 1 and array.shape[2] == 1:
        array = array[..., 0]
    expected_ndim = 2 if channels == 1 else 3
    if array.ndim != expected_ndim or (channels > 1 and array.shape[2] != channels):
        expected = '(H, W)' if channels == 1 else f'(H, W, {channels})'
        raise ValueError(f"encoding '{encoding}' expects shape {expected}, got {array.shape}")
    height, width = array.shape[:2]
    return Image(header=make_header(frame_id, stamp), height=height, width=width, encoding=encoding,
                 is_bigendian=int(_NATIVE_IS_BIG), step=width * channels * array.itemsize,
                 data=to_uint8_array(array))


def image_to_numpy(msg, *, copy=False):
    """The pixels of ``msg`` as (H, W) or (H, W, C) in native byte order.

    Without ``copy`` the result is a view of ``msg.data`` when no byte swap is needed (fast; it shares
    memory with the message).
    """
    scalar, channels = _layout(msg.encoding)
    height, width = int(msg.height), int(msg.width)
    itemsize = np.dtype(scalar).itemsize
    row_bytes = width * channels * itemsize
    if msg.step < row_bytes:
        raise ValueError(f"Image step is {msg.step}, expected at least width * channels * bytes = "
                         f"{width} * {channels} * {itemsize} = {row_bytes} for '{msg.encoding}'")
    data = as_uint8_ndarray(msg.data)
    expected = msg.step * height
    if data.size != expected:
        raise ValueError(f'Image data holds {data.size} bytes, expected step * height = '
                         f'{msg.step} * {height} = {expected}')
    wire = np.dtype(scalar).newbyteorder('>' if msg.is_bigendian else '<')
    shape = image_shape(msg.encoding, height, width)
    if height * width == 0:
        return np.zeros(shape, dtype=scalar)
    strides = (msg.step, channels * itemsize, itemsize)[:len(shape)]
    pixels = np.ndarray(shape=shape, dtype=wire, buffer=data, strides=strides)
    if wire.isnative:
        return pixels.copy() if copy else pixels
    return pixels.astype(wire.newbyteorder('='))


def depth_to_metres(msg):
    """float32 (H, W) depth in metres from a 16UC1 (mm) or 32FC1 (m) Image; invalid readings -> NaN."""
    if msg.encoding not in DEPTH_ENCODINGS:
        raise ValueError(f"depth image encoding '{msg.encoding}' is not a REP 118 depth encoding, "
                         f'expected one of {", ".join(DEPTH_ENCODINGS)}')
    raw = image_to_numpy(msg)
    if msg.encoding == '16UC1':
        metres = raw.astype(np.float32) * np.float32(0.001)
        metres[raw == 0] = np.nan
        return metres
    metres = raw.astype(np.float32, copy=True)
    metres[~np.isfinite(metres) | (metres <= 0)] = np.nan
    return metres


def metres_to_depth_image(depth, encoding='32FC1', frame_id='', stamp=None):
    """A REP 118 depth Image from float (H, W) metres; NaN, inf and values <= 0 become "no reading".

    16UC1 rounds to whole millimetres; depths beyond its 65.535 m range also become 0 (invalid).
    """
    depth = np.asarray(depth, dtype=np.float32)
    invalid = ~np.isfinite(depth) | (depth <= 0)
    if encoding == '32FC1':
        return numpy_to_image(np.where(invalid, np.float32(np.nan), depth), '32FC1', frame_id, stamp)
    if encoding == '16UC1':
        millimetres = np.rint(np.where(invalid, 0.0, depth) * 1000.0)
        millimetres[millimetres > np.iinfo(np.uint16).max] = 0
        return numpy_to_image(millimetres.astype(np.uint16), '16UC1', frame_id, stamp)
    raise ValueError(f"depth encoding must be one of {', '.join(DEPTH_ENCODINGS)}, got '{encoding}'")


def colour_to_rgb(msg):
    """uint8 (H, W, 3) RGB from an rgb8 or bgr8 Image; ValueError naming the encoding otherwise."""
    if msg.encoding not in ('rgb8', 'bgr8'):
        raise ValueError(f"colour image encoding '{msg.encoding}' is not supported, expected rgb8 or bgr8")
    pixels = image_to_numpy(msg)
    return np.ascontiguousarray(pixels[..., ::-1] if msg.encoding == 'bgr8' else pixels)
