"""PCL's ``pcl_mls_smoothing`` (Debian's pcl-tools) as a reference for the benchmark only; never used at
run time. Clouds travel through binary PCD files in a temporary directory."""
import os
import re
import shutil
import subprocess
import tempfile
import time

import numpy as np

TOOL = 'pcl_mls_smoothing'


def available():
    return shutil.which(TOOL) is not None


def write_pcd(path, points):
    points = np.ascontiguousarray(points, dtype=np.float32)
    header = ('# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
              f'WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\nDATA binary\n')
    with open(path, 'wb') as f:
        f.write(header.encode('ascii'))
        f.write(points.tobytes())


def read_pcd_xyz(path):
    """x, y, z of a binary PCD file (any other fields, e.g. PCL's padding and normals, skipped)."""
    with open(path, 'rb') as f:
        data = f.read()
    header_end = data.index(b'DATA binary\n') + len(b'DATA binary\n')
    header = dict(line.split(' ', 1) for line in data[:header_end].decode('ascii').splitlines()
                  if line and not line.startswith('#'))
    names = header['FIELDS'].split()
    sizes = [int(s) for s in header['SIZE'].split()]
    counts = [int(c) for c in header['COUNT'].split()]
    offsets = np.cumsum([0] + [s * c for s, c in zip(sizes, counts)])
    record = int(offsets[-1])
    count = int(header['POINTS'])
    raw = np.frombuffer(data, dtype=np.uint8, count=count * record, offset=header_end).reshape(count, record)
    columns = [raw[:, offsets[names.index(axis)]:offsets[names.index(axis)] + 4].copy().view(np.float32)[:, 0]
               for axis in 'xyz']
    return np.stack(columns, axis=1).astype(np.float64)


def pcl_mls(points, radius, order=2):
    """Run pcl_mls_smoothing -> (smoothed (M,3), PCL's own compute time in ms, wall time incl. I/O in ms)."""
    with tempfile.TemporaryDirectory(prefix='pcl_mls_') as directory:
        source, target = os.path.join(directory, 'in.pcd'), os.path.join(directory, 'out.pcd')
        write_pcd(source, points)
        start = time.perf_counter()
        completed = subprocess.run([TOOL, source, target, '-radius', str(radius), '-sqr_gauss_param',
                                    str(radius ** 2), '-polynomial_order', str(order)],
                                   capture_output=True, text=True, check=True, timeout=120)
        wall_ms = (time.perf_counter() - start) * 1e3
        # Its log prints "[done, X ms : N points]" for loading, smoothing and saving; smoothing is second.
        reported = re.findall(r'\[done, ([0-9.]+) ms', completed.stdout + completed.stderr)
        compute_ms = float(reported[1]) if len(reported) >= 2 else float('nan')
        return read_pcd_xyz(target), compute_ms, wall_ms
