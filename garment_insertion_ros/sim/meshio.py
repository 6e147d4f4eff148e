"""Minimal triangle-mesh readers for user bodies (Wavefront OBJ, ASCII or binary STL), and the .obj files
the simulator hands its meshes to PyBullet in.

Only what is needed here: vertex positions and triangles (polygons are fan-triangulated).
"""
import atexit
import hashlib
import os
import shutil
import struct
import tempfile

import numpy as np


def load_mesh(path):
    """Return (vertices (V, 3) float64, triangles (F, 3) int64)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == '.obj':
        return _load_obj(path)
    if ext == '.stl':
        return _load_stl(path)
    raise ValueError(f'{path}: unsupported mesh format {ext!r} (use .obj or .stl)')


def _load_obj(path):
    vertices, triangles = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == 'v':
                vertices.append([float(v) for v in parts[1:4]])
            elif parts[0] == 'f':
                # "f 1/2/3 4/5/6 ..." -> vertex indices; negative indices count from the end.
                ids = [int(token.split('/')[0]) for token in parts[1:]]
                ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
                triangles += [(ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1)]
    if not vertices or not triangles:
        raise ValueError(f'{path}: no vertices or faces found')
    return np.asarray(vertices, float), np.asarray(triangles, np.int64)


def _load_stl(path):
    with open(path, 'rb') as f:
        data = f.read()
    count = struct.unpack('<I', data[80:84])[0] if len(data) >= 84 else -1
    if count >= 0 and len(data) == 84 + 50 * count:
        records = np.frombuffer(data[84:], dtype=np.dtype([('n', '<f4', 3), ('v', '<f4', (3, 3)), ('a', '<u2')]))
        corners = records['v'].reshape(-1, 3).astype(float)
    else:
        corners = np.array([[float(x) for x in line.split()[1:4]]
                            for line in data.decode('ascii', 'replace').splitlines()
                            if line.strip().startswith('vertex')])
    if len(corners) == 0 or len(corners) % 3:
        raise ValueError(f'{path}: not a readable STL file')
    vertices, inverse = np.unique(np.round(corners, 9), axis=0, return_inverse=True)
    return vertices, inverse.reshape(-1, 3).astype(np.int64)


def obj_text(vertices, triangles):
    """Wavefront OBJ text of a triangle mesh, coordinates in full double precision (``repr``)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    text = ''.join(f'v {x!r} {y!r} {z!r}\n' for x, y, z in vertices.tolist())
    return text + ''.join(f'f {a + 1} {b + 1} {c + 1}\n' for a, b, c in triangles.tolist())


def write_obj(path, vertices, triangles):
    with open(path, 'w') as f:
        f.write(obj_text(vertices, triangles))


_CACHE = {'dir': None}


def cached_obj(vertices, triangles):
    """Path of an .obj file holding this mesh, written once per process into a temporary folder (removed
    at exit) and named by its content (``obj_text``: the exact doubles)."""
    text = obj_text(vertices, triangles)
    if _CACHE['dir'] is None:
        _CACHE['dir'] = tempfile.mkdtemp(prefix='garment_meshes_')
        atexit.register(shutil.rmtree, _CACHE['dir'], True)
    path = os.path.join(_CACHE['dir'], hashlib.sha1(text.encode()).hexdigest()[:20] + '.obj')
    if not os.path.exists(path):
        partial = f'{path}.{os.getpid()}.tmp'
        with open(partial, 'w') as f:
            f.write(text)
        os.replace(partial, path)
    return path
