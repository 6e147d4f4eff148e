"""Minimal triangle-mesh readers for user bodies (Wavefront OBJ, ASCII or binary STL), and the .obj files
the simulator hands its meshes to PyBullet in.

Only what is needed here: vertex positions and triangles (polygons are fan-triangulated).
"""
import atexit
import dataclasses
import hashlib
import json
import os
import shutil
import struct
import tempfile
import time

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


# ---------------------------------------------------------------- collision shapes of user meshes
# A scan may have 100,000 triangles; cloth contact against a triangle mesh costs per triangle near the cloth,
# so a user mesh collides through a lighter stand-in made once per file and cached on disk:
# - 'simplified': the mesh decimated (quadric error) to at most ``max_triangles``, one concave triangle mesh;
# - 'decomposed': that simplified mesh split into convex hulls (V-HACD), each a convex shape like the
#   built-in bodies' primitives;
# - 'exact': the mesh as given.
COLLISION_MODES = ('simplified', 'decomposed', 'exact')
DEFAULT_MAX_TRIANGLES = 1000
CACHE_VERSION = 2        # part of every cache entry's name: bump it when the way stand-ins are made changes
ERROR_SAMPLES = 4000


@dataclasses.dataclass
class CollisionMesh:
    parts: list               # [(vertices (V, 3), triangles (F, 3))] in mesh units, before any scale
    convex: bool              # the parts collide as convex hulls (else each is a concave triangle mesh)
    mode: str
    source_triangles: int
    error: dict               # distance between the mesh and its stand-in, mesh units: mean, p95, max
    seconds: float            # time taken to make it (0 when it came from the cache)
    cached: bool

    @property
    def triangles(self):
        return int(sum(len(t) for _, t in self.parts))

    def describe(self, scale=1.0, unit=''):
        e = {k: v * scale for k, v in self.error.items()}
        return (f'{self.mode}: {len(self.parts)} part(s), {self.triangles} triangles from {self.source_triangles}; '
                f'surface error mean {e["mean"]:.4g}, p95 {e["p95"]:.4g}, max {e["max"]:.4g}{unit}'
                + (' (cached)' if self.cached else f' (made in {self.seconds:.1f} s)'))


def _o3d_mesh(vertices, triangles):
    import open3d as o3d
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(vertices, np.float64)),
                                     o3d.utility.Vector3iVector(np.asarray(triangles, np.int32)))
    mesh.remove_duplicated_vertices()
    mesh.remove_degenerate_triangles()
    mesh.remove_unreferenced_vertices()
    return mesh


def simplify_mesh(vertices, triangles, max_triangles, min_component_triangles=20):
    """(vertices, triangles) decimated by quadric error to about ``max_triangles`` (unchanged if fewer).

    Each connected piece is decimated on its own, with a share of the budget in proportion to its size
    (at least ``min_component_triangles``): decimated together, a hand's forearm and palm were lost."""
    import open3d as o3d
    if len(triangles) <= max_triangles:
        return np.asarray(vertices, float), np.asarray(triangles, np.int64)
    mesh = _o3d_mesh(vertices, triangles)
    pieces, counts, _ = mesh.cluster_connected_triangles()
    pieces, total = np.asarray(pieces), len(mesh.triangles)
    out_v, out_t, offset = [], [], 0
    for piece, count in enumerate(counts):
        part = o3d.geometry.TriangleMesh(mesh)
        part.remove_triangles_by_mask(pieces != piece)
        part.remove_unreferenced_vertices()
        target = max(min_component_triangles, int(max_triangles * count / total))
        if count > target:
            part = part.simplify_quadric_decimation(target_number_of_triangles=target)
            part.remove_degenerate_triangles()
            part.remove_unreferenced_vertices()
        out_v.append(np.asarray(part.vertices, float))
        out_t.append(np.asarray(part.triangles, np.int64) + offset)
        offset += len(out_v[-1])
    return np.concatenate(out_v), np.concatenate(out_t)


class _QuietFd:
    """Silences a C library's writes to stdout (V-HACD prints its whole progress there)."""

    def __enter__(self):
        import sys
        sys.stdout.flush()
        self._saved = os.dup(1)
        self._null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self._null, 1)

    def __exit__(self, *exc):
        os.dup2(self._saved, 1)
        os.close(self._saved)
        os.close(self._null)


def _read_obj_groups(path):
    """The ``o`` objects of an .obj file (V-HACD's output: one per hull) as [(vertices, triangles)]."""
    groups, vertices, faces = [], [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == 'o' and faces:
                groups.append(faces)
                faces = []
            elif parts[0] == 'v':
                vertices.append([float(v) for v in parts[1:4]])
            elif parts[0] == 'f':
                ids = [int(token.split('/')[0]) - 1 for token in parts[1:]]
                faces += [(ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1)]
    if faces:
        groups.append(faces)
    vertices = np.asarray(vertices, float)
    out = []
    for faces in groups:
        faces = np.asarray(faces, np.int64)
        used, inverse = np.unique(faces, return_inverse=True)
        out.append((vertices[used], inverse.reshape(-1, 3)))
    return out


def convex_decomposition(vertices, triangles, resolution=200000, concavity=0.001, max_hull_vertices=64):
    """Convex hulls (V-HACD, PyBullet's build) covering the mesh: [(vertices, triangles)]."""
    import pybullet as p
    folder = tempfile.mkdtemp(prefix='garment_vhacd_')
    try:
        source, target = os.path.join(folder, 'in.obj'), os.path.join(folder, 'out.obj')
        write_obj(source, vertices, triangles)
        with _QuietFd():
            p.vhacd(source, target, os.path.join(folder, 'log.txt'), resolution=int(resolution),
                    maxNumVerticesPerCH=int(max_hull_vertices), concavity=float(concavity))
        hulls = _read_obj_groups(target) if os.path.exists(target) else []
    finally:
        shutil.rmtree(folder, True)
    if not hulls:
        raise ValueError('convex decomposition produced no hulls')
    return hulls


def _surface_samples(vertices, triangles, count, rng):
    corners = np.asarray(vertices, float)[np.asarray(triangles)]
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    picked = rng.choice(len(corners), size=count, p=areas / areas.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    c = corners[picked]
    return c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])


def _distance_to(vertices, triangles, points):
    import open3d as o3d
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                        o3d.core.Tensor(np.asarray(triangles, np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy().astype(float)


def _inside_convex(hull_vertices, hull_triangles, points, tolerance):
    """Mask of points inside a convex hull by more than ``tolerance`` (all its face planes)."""
    corners = hull_vertices[hull_triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    offsets = np.einsum('fi,fi->f', normals, corners[:, 0])
    centre = hull_vertices.mean(axis=0)
    outward = np.where(normals @ centre - offsets > 0, -1.0, 1.0)      # orient every face away from the centre
    signed = (points @ normals.T - offsets) * outward
    return np.all(signed < -tolerance, axis=1)


def surface_error(vertices, triangles, parts, convex, samples=ERROR_SAMPLES, seed=0):
    """Two-sided distance between a mesh and its collision stand-in, from area-uniform samples of each:
    {'mean', 'p95', 'max'} in mesh units. Samples of a hull's surface inside another hull do not count
    (the cloth never meets them)."""
    rng = np.random.default_rng(seed)
    every_v = np.concatenate([v for v, _ in parts])
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    every_t = np.concatenate([t + o for (_, t), o in zip(parts, offsets)])
    forward = _distance_to(every_v, every_t, _surface_samples(vertices, triangles, samples, rng))
    on_parts = _surface_samples(every_v, every_t, samples, rng)
    if convex and len(parts) > 1:
        tolerance = 1e-6 * float(np.ptp(every_v, axis=0).max())
        hidden = np.zeros(len(on_parts), bool)
        for v, t in parts:
            hidden |= _inside_convex(v, t, on_parts, tolerance)
        on_parts = on_parts[~hidden]
    distances = np.concatenate([forward, _distance_to(vertices, triangles, on_parts)])
    return {'mean': float(distances.mean()), 'p95': float(np.percentile(distances, 95)),
            'max': float(distances.max())}


def collision_cache_dir():
    """Where collision stand-ins are kept: $GIR_MESH_CACHE, else ~/.cache/garment_insertion_ros/collision."""
    return os.environ.get('GIR_MESH_CACHE') or os.path.join(os.path.expanduser('~'), '.cache',
                                                            'garment_insertion_ros', 'collision')


def collision_mesh(path, mode='decomposed', max_triangles=DEFAULT_MAX_TRIANGLES, cache_dir=None):
    """The collision stand-in of a user mesh file (see COLLISION_MODES), made once per file content and
    settings and then read from the cache."""
    if mode not in COLLISION_MODES:
        raise ValueError(f'unknown mesh collision mode {mode!r}; choose from {", ".join(COLLISION_MODES)}')
    with open(path, 'rb') as f:
        digest = hashlib.sha1(f.read()).hexdigest()[:20]
    folder = os.path.join(cache_dir or collision_cache_dir(), f'v{CACHE_VERSION}_{digest}_{mode}_{int(max_triangles)}')
    report_path = os.path.join(folder, 'report.json')
    if os.path.exists(report_path):
        with open(report_path) as f:
            report = json.load(f)
        parts = [load_mesh(os.path.join(folder, name)) for name in report['parts']]
        return CollisionMesh(parts, report['convex'], mode, report['source_triangles'], report['error'], 0.0, True)
    started = time.perf_counter()
    vertices, triangles = load_mesh(path)
    if mode == 'exact':
        parts, convex = [(vertices, triangles)], False
    else:
        simple = simplify_mesh(vertices, triangles, max_triangles)
        if mode == 'simplified':
            parts, convex = [simple], False
        else:
            parts, convex = convex_decomposition(*simple), True
    error = surface_error(vertices, triangles, parts, convex)
    seconds = time.perf_counter() - started
    partial = f'{folder}.{os.getpid()}.tmp'
    os.makedirs(partial, exist_ok=True)
    names = [f'part_{i:03d}.obj' for i in range(len(parts))]
    for name, (v, t) in zip(names, parts):
        write_obj(os.path.join(partial, name), v, t)
    with open(os.path.join(partial, 'report.json'), 'w') as f:
        json.dump({'source': os.path.abspath(path), 'parts': names, 'convex': convex, 'mode': mode,
                   'source_triangles': int(len(triangles)), 'error': error, 'seconds': seconds}, f, indent=1)
    try:
        os.replace(partial, folder)
    except OSError:            # another process made it first
        shutil.rmtree(partial, True)
    return CollisionMesh(parts, convex, mode, int(len(triangles)), error, seconds, False)
