"""sensor_msgs/CompressedImage of image_transport's ``compressed`` and ``compressedDepth`` transports <-> numpy,
as bags recorded on a robot often hold them (``.../image_raw/compressed``, ``.../image_raw/compressedDepth``).

``compressed`` (colour): ``format`` is ``"<raw encoding>; <jpeg|png> compressed <bgr8|rgb8>"`` (or just
``jpeg``/``png``); the data is the JPEG or PNG file, whose pixels OpenCV decodes as BGR.

``compressedDepth``: ``format`` is ``"<16UC1|32FC1>; compressedDepth[ png|rvl]"``; the data starts with the
transport's 12-byte ConfigHeader (int32 format, float32 depthQuantA, depthQuantB, little-endian as on the
robots that write it), then a 16-bit PNG: millimetres for 16UC1, for 32FC1 the quantised inverse depth
v = A / z + B (0: no reading), so z = A / (v - B). RVL-compressed depth is refused with the reason.
"""
import struct

import cv2
import numpy as np
from sensor_msgs.msg import CompressedImage

from garment_insertion_ros.ros.buffers import as_uint8_ndarray, to_uint8_array
from garment_insertion_ros.ros.header import make_header
from garment_insertion_ros.ros.image import colour_to_rgb, depth_to_metres

DEPTH_HEADER = struct.Struct('<iff')     # compressed_depth_image_transport::ConfigHeader
INV_DEPTH = 0                            # its format enum (UNDEFINED = -1)


def colour_message_to_rgb(msg):
    """uint8 (H, W, 3) RGB from an Image (rgb8, bgr8) or a ``compressed`` CompressedImage."""
    return compressed_to_rgb(msg) if isinstance(msg, CompressedImage) else colour_to_rgb(msg)


def depth_message_to_metres(msg):
    """float32 (H, W) metres (NaN: no reading) from an Image (16UC1, 32FC1) or a ``compressedDepth`` one."""
    return compressed_depth_to_metres(msg) if isinstance(msg, CompressedImage) else depth_to_metres(msg)


def compressed_to_rgb(msg):
    if 'compresseddepth' in msg.format.lower():
        raise ValueError(f"a compressedDepth image ('{msg.format}') came on the colour topic")
    pixels = cv2.imdecode(as_uint8_ndarray(msg.data), cv2.IMREAD_COLOR) if len(msg.data) else None
    if pixels is None:
        raise ValueError(f"compressed colour image ('{msg.format}', {len(msg.data)} bytes) could not be decoded")
    return np.ascontiguousarray(pixels[..., ::-1])


def compressed_depth_to_metres(msg):
    encoding, compression = _depth_format(msg.format)
    data = as_uint8_ndarray(msg.data)
    if data.size <= DEPTH_HEADER.size:
        raise ValueError(f'compressedDepth image of {data.size} bytes: no room for its {DEPTH_HEADER.size}-byte '
                         f'header and an image')
    header_format, quant_a, quant_b = DEPTH_HEADER.unpack(data[:DEPTH_HEADER.size].tobytes())
    if header_format != INV_DEPTH:
        raise ValueError(f'compressedDepth header format {header_format}: the image has no compression config')
    if compression != 'png':
        raise ValueError(f"compressedDepth '{compression}' is not supported: publish the depth raw or with the "
                         f"transport's format png")
    values = cv2.imdecode(data[DEPTH_HEADER.size:], cv2.IMREAD_UNCHANGED)
    if values is None or values.dtype != np.uint16 or values.ndim != 2:
        raise ValueError(f"compressedDepth ('{msg.format}') does not hold a one-channel 16-bit PNG")
    valid = values > 0
    metres = np.full(values.shape, np.nan, np.float32)
    if encoding == '16UC1':
        metres[valid] = values[valid].astype(np.float32) * np.float32(0.001)
    else:
        with np.errstate(divide='ignore'):
            metres[valid] = np.float32(quant_a) / (values[valid].astype(np.float32) - np.float32(quant_b))
        metres[~np.isfinite(metres) | (metres <= 0)] = np.nan
    return metres


def _depth_format(text):
    """('16UC1' | '32FC1', 'png' | 'rvl' | ...) from a compressedDepth format string."""
    encoding, _, rest = text.partition(';')
    words = rest.split()
    if not words or words[0].lower() != 'compresseddepth':
        raise ValueError(f"'{text}' is not a compressedDepth format (e.g. '16UC1; compressedDepth png')")
    encoding = encoding.strip()
    if encoding not in ('16UC1', '32FC1'):
        raise ValueError(f"compressedDepth of '{encoding}': expected 16UC1 (mm) or 32FC1 (m) depth")
    return encoding, (words[1].lower() if len(words) > 1 else 'png')


def rgb_to_compressed(rgb, image_format='jpeg', frame_id='', stamp=None, quality=90):
    """A ``compressed`` CompressedImage of uint8 (H, W, 3) RGB, as image_transport writes it."""
    ok, data = cv2.imencode('.jpg' if image_format == 'jpeg' else '.png', np.asarray(rgb)[..., ::-1],
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality)] if image_format == 'jpeg' else [])
    if not ok:
        raise ValueError(f'could not encode the image as {image_format}')
    return CompressedImage(header=make_header(frame_id, stamp), format=f'rgb8; {image_format} compressed bgr8',
                           data=to_uint8_array(data.ravel()))


def metres_to_compressed_depth(depth, encoding='16UC1', frame_id='', stamp=None, depth_max=10.0,
                               depth_quantization=100.0):
    """A ``compressedDepth`` CompressedImage (png) of float (H, W) metres, quantised as the transport does
    (its defaults: depth_max 10 m, depth_quantization 100); NaN, inf, <= 0 and >= depth_max: no reading."""
    depth = np.asarray(depth, np.float64)
    valid = np.isfinite(depth) & (depth > 0) & (depth < depth_max)
    quant_a = quant_b = 0.0
    if encoding == '16UC1':
        values = np.where(valid, np.rint(np.where(valid, depth, 0) * 1000.0), 0)
    elif encoding == '32FC1':
        quant_a = depth_quantization * (depth_quantization + 1.0)
        quant_b = 1.0 - quant_a / depth_max
        values = np.where(valid, np.floor(quant_a / np.where(valid, depth, 1.0) + quant_b), 0)
    else:
        raise ValueError(f"compressedDepth encoding must be 16UC1 or 32FC1, got '{encoding}'")
    ok, png = cv2.imencode('.png', np.clip(values, 0, 65535).astype(np.uint16))
    if not ok:
        raise ValueError('could not encode the depth image as png')
    header = np.frombuffer(DEPTH_HEADER.pack(INV_DEPTH, quant_a, quant_b), np.uint8)
    return CompressedImage(header=make_header(frame_id, stamp), format=f'{encoding}; compressedDepth png',
                           data=to_uint8_array(np.concatenate([header, png.ravel()])))
