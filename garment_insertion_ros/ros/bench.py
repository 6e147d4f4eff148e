"""``garment-insertion bench conversions``: numpy <-> message conversion times for 640x480 frames.

Each conversion is timed on a message that went through CDR serialization first, so ``*_to_numpy``
reads the ``array.array`` data a subscriber actually receives.
"""
import statistics
import time

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from garment_insertion_ros.ros.image import image_to_numpy, metres_to_depth_image, numpy_to_image, depth_to_metres
from garment_insertion_ros.ros.pointcloud import (pack_rgb, pointcloud2_to_structured, pointcloud2_to_xyz,
                                                   xyz_to_pointcloud2)

HELP = 'time numpy <-> PointCloud2 / Image conversions for 640x480 frames (median ms)'


def add_arguments(parser):
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--repeats', type=int, default=30, help='timed repetitions per conversion')


def _median_ms(function, repeats):
    function()  # warm-up: first-call allocations and imports are not what we measure
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def _received(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def _cases(width, height):
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, (height, width, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth_m = rng.uniform(0.3, 3.0, (height, width)).astype(np.float32)
    depth_mm = (depth_m * 1000).astype(np.uint16)
    cloud_msg = _received(xyz_to_pointcloud2(points.reshape(-1, 3)))
    colour_fields = {'rgb': pack_rgb(rgb)}
    coloured_msg = _received(xyz_to_pointcloud2(points, extra_fields=colour_fields))
    rgb_msg, mm_msg, m_msg = (_received(numpy_to_image(a, e)) for a, e in
                              ((rgb, 'rgb8'), (depth_mm, '16UC1'), (depth_m, '32FC1')))
    return [
        ('pointcloud2_from_numpy', f'{height * width} points xyz float32',
         lambda: xyz_to_pointcloud2(points.reshape(-1, 3))),
        ('pointcloud2_to_numpy', f'{height * width} points xyz float32', lambda: pointcloud2_to_xyz(cloud_msg)),
        ('pointcloud2_from_numpy_xyzrgb', f'{height}x{width} organized, xyz + packed rgb',
         lambda: xyz_to_pointcloud2(points, extra_fields=colour_fields)),
        ('pointcloud2_to_numpy_xyzrgb', f'{height}x{width} organized, all fields',
         lambda: pointcloud2_to_structured(coloured_msg)),
        ('image_from_numpy_rgb8', f'{width}x{height}', lambda: numpy_to_image(rgb, 'rgb8')),
        ('image_to_numpy_rgb8', f'{width}x{height}', lambda: image_to_numpy(rgb_msg, copy=True)),
        ('image_from_numpy_16UC1', f'{width}x{height}', lambda: numpy_to_image(depth_mm, '16UC1')),
        ('image_to_numpy_16UC1', f'{width}x{height}', lambda: image_to_numpy(mm_msg, copy=True)),
        ('image_from_numpy_32FC1', f'{width}x{height}', lambda: numpy_to_image(depth_m, '32FC1')),
        ('image_to_numpy_32FC1', f'{width}x{height}', lambda: image_to_numpy(m_msg, copy=True)),
        ('depth_to_metres_16UC1', f'{width}x{height} mm -> m, 0 -> NaN', lambda: depth_to_metres(mm_msg)),
        ('metres_to_depth_image_16UC1', f'{width}x{height} m -> mm', lambda: metres_to_depth_image(depth_m, '16UC1')),
    ]


def run(args):
    rows = []
    for name, size, function in _cases(args.width, args.height):
        rows.append({'name': name, 'size': size, 'ms_median': round(_median_ms(function, args.repeats), 3),
                     'repeats': args.repeats})
        print(f'{name:32s} {size:34s} {rows[-1]["ms_median"]:8.3f} ms (median of {args.repeats})', flush=True)
    return rows
