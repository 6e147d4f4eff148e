"""Bodies the opening interacts with: a rigid, static compound of primitives or a user mesh.

A BodySpec is plain data (JSON/YAML friendly) so a data shard or a scene file regenerates it exactly.
Its ``position`` is the body centre used to centre the scene (paper, Sec. V); primitives are given in the
body frame. Sizes are normalised (opening radius = 1); ``head_parts``/``hand_parts`` are built in metres
and divided by the scene's opening radius.
"""
import dataclasses

import numpy as np

from garment_insertion_ros.sim import geometry, meshio
from garment_insertion_ros.sim.primitives import Primitive, contains, local_mesh, project_to_surface

# Integer codes stored in the shards (names go to the shard metadata).
# Append only: codes already written to shards must keep their meaning.
BODY_KINDS = ('cylinder', 'sphere', 'box', 'diagonal_boxes', 't_shape', 'head', 'hand', 'mesh', 'compound')
TRAIN_KINDS = ('cylinder', 'sphere', 'box')
UNSEEN_KINDS = ('diagonal_boxes', 't_shape')


@dataclasses.dataclass
class BodySpec:
    kind: str
    primitives: list = dataclasses.field(default_factory=list)   # Primitive, body frame
    position: tuple = (0.0, 0.0, 0.0)
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)
    mesh_path: str = ''             # user mesh (OBJ/STL), body frame before ``mesh_scale``
    mesh_scale: float = 1.0
    concave: bool = True            # user mesh collides as a triangle mesh, not its convex hull
    # how a concave user mesh collides (meshio.COLLISION_MODES): through convex hulls of its simplified
    # form ('decomposed'), its simplified form ('simplified') or as given ('exact'); made once, cached
    mesh_collision: str = 'decomposed'

    @property
    def kind_code(self):
        return BODY_KINDS.index(self.kind)

    def to_dict(self):
        return {'kind': self.kind, 'primitives': [p.to_dict() for p in self.primitives],
                'position': list(self.position), 'orientation': list(self.orientation),
                'mesh_path': self.mesh_path, 'mesh_scale': self.mesh_scale, 'concave': self.concave,
                'mesh_collision': self.mesh_collision}

    @classmethod
    def from_dict(cls, d):
        d = dict(d)
        d['primitives'] = [Primitive(**p) for p in d.get('primitives', [])]
        d['position'] = tuple(d.get('position', (0, 0, 0)))
        d['orientation'] = tuple(d.get('orientation', (0, 0, 0, 1)))
        return cls(**d)

    def world_primitives(self):
        """Primitives posed in the world frame."""
        placed = []
        for prim in self.primitives:
            position = geometry.transform_points([prim.position], self.position, self.orientation)[0]
            orientation = geometry.quat_multiply(self.orientation, prim.orientation)
            placed.append(Primitive(prim.kind, prim.size, tuple(position), tuple(orientation)))
        return placed

    def within(self, points, margin, surface=None):
        """Mask of points inside the body or closer than ``margin`` to it (grippers must stay out).

        Primitive bodies use exact inside tests of the inflated primitives; user meshes fall back to the
        distance to ``surface`` points (their point cloud)."""
        points = np.atleast_2d(np.asarray(points, float))
        if self.mesh_path:
            surface = surface_points(self, 512) if surface is None else surface
            distance = np.linalg.norm(points[:, None, :] - surface[None, :, :], axis=2).min(axis=1)
            return distance < margin
        mask = np.zeros(len(points), bool)
        for prim in self.world_primitives():
            mask |= contains(prim, points, tolerance=-margin)
        return mask

    def world_mesh(self):
        """One triangle soup of the whole body in the world frame: (V, 3), (F, 3), (F,) part index."""
        if self.mesh_path:
            vertices, tris = meshio.load_mesh(self.mesh_path)
            vertices = geometry.transform_points(vertices * self.mesh_scale, self.position, self.orientation)
            return vertices, tris, np.zeros(len(tris), np.int64)
        all_v, all_t, all_part = [], [], []
        offset = 0
        for index, prim in enumerate(self.world_primitives()):
            v, t = local_mesh(prim)
            all_v.append(geometry.transform_points(v, prim.position, prim.orientation))
            all_t.append(t + offset)
            all_part.append(np.full(len(t), index))
            offset += len(v)
        return np.concatenate(all_v), np.concatenate(all_t), np.concatenate(all_part)


# ---------------------------------------------------------------- point cloud

def farthest_point_subset(points, count, rng):
    """Indices of ``count`` points picked greedily farthest from those already picked (even spacing)."""
    count = min(count, len(points))
    chosen = np.empty(count, np.int64)
    chosen[0] = rng.integers(len(points))
    distance = np.linalg.norm(points - points[chosen[0]], axis=1)
    for i in range(1, count):
        chosen[i] = int(np.argmax(distance))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[i]], axis=1))
    return chosen


def surface_points(spec, count=512, seed=0, oversample=6):
    """(count, 3) body surface points with uniform density (float32).

    Area-weighted sampling of the triangles, minus the parts hidden inside other primitives of the same
    body, then farthest-point thinning so the density is even rather than merely uniform on average.
    """
    rng = np.random.default_rng(seed)
    vertices, tris, part = spec.world_mesh()
    corners = vertices[tris]
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    candidates = count * oversample
    picked = rng.choice(len(tris), size=candidates, p=areas / areas.sum())
    u, v = rng.random(candidates), rng.random(candidates)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    c = corners[picked]
    points = c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])
    if not spec.mesh_path:
        placed = spec.world_primitives()
        owner = part[picked]
        for index, prim in enumerate(placed):
            mine = owner == index
            points[mine] = project_to_surface(prim, points[mine])
        keep = np.ones(len(points), bool)
        for index, prim in enumerate(placed if len(placed) > 1 else []):
            keep &= ~((owner != index) & contains(prim, points))
        points = points[keep]
    return points[farthest_point_subset(points, count, rng)].astype(np.float32)


# ---------------------------------------------------------------- PyBullet

BODY_COLOUR = (0.25, 0.45, 0.85, 1.0)   # blue, as in the paper's figures; the ring is red


def spawn(client, spec, colour=BODY_COLOUR):
    """Create the static body in PyBullet; returns the list of body ids (one per primitive)."""
    import pybullet as p
    from garment_insertion_ros.sim.primitives import collision_shape_arguments
    # Meshes go to PyBullet as .obj files, not as vertex lists: PyBullet keeps every shape made from a
    # vertex list for the life of the process (about 50 kB each, not freed by disconnect), which made
    # each episode reset of a head scene (four ellipsoid hulls) grow the process by about 0.36 MB.
    # collision_shape_arguments hands the ellipsoid hulls over as files too.
    ids = []
    if spec.mesh_path:
        if spec.concave:
            stand_in = meshio.collision_mesh(spec.mesh_path, spec.mesh_collision)
            parts, flags = stand_in.parts, 0 if stand_in.convex else p.GEOM_FORCE_CONCAVE_TRIMESH
        else:   # one convex hull of the whole mesh (PyBullet's own)
            parts, flags = [meshio.load_mesh(spec.mesh_path)], 0
        # One static body per part, like the primitives: every convex hull is its own collision shape.
        for vertices, tris in parts:
            path = meshio.cached_obj(vertices * spec.mesh_scale, tris)
            col = p.createCollisionShape(p.GEOM_MESH, fileName=path, flags=flags, physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_MESH, fileName=path, rgbaColor=colour, physicsClientId=client)
            ids.append(p.createMultiBody(0, col, vis, list(spec.position), list(spec.orientation),
                                         physicsClientId=client))
        return ids
    for prim in spec.world_primitives():
        args = collision_shape_arguments(prim)
        col = p.createCollisionShape(physicsClientId=client, **args)
        if args['shapeType'] == p.GEOM_MESH:
            vis = p.createVisualShape(p.GEOM_MESH, fileName=meshio.cached_obj(*local_mesh(prim)),
                                      rgbaColor=colour, physicsClientId=client)
        elif args['shapeType'] in (p.GEOM_CAPSULE, p.GEOM_CYLINDER):
            vis = p.createVisualShape(args['shapeType'], radius=args['radius'], length=args['height'],
                                      rgbaColor=colour, physicsClientId=client)
        else:
            vis = p.createVisualShape(physicsClientId=client, rgbaColor=colour, **args)
        ids.append(p.createMultiBody(0, col, vis, list(prim.position), list(prim.orientation),
                                     physicsClientId=client))
    return ids


# ---------------------------------------------------------------- shape families

def random_orientation(rng, max_tilt):
    """Random yaw, and the body's z axis tilted from vertical by up to ``max_tilt`` radians."""
    yaw = geometry.quat_from_axis_angle((0, 0, 1), rng.uniform(0, 2 * np.pi))
    tilt_axis = rng.normal(size=3)
    tilt_axis[2] = 0
    tilt = geometry.quat_from_axis_angle(tilt_axis, rng.uniform(0, max_tilt))
    return tuple(geometry.quat_multiply(tilt, yaw))


def sample_training_body(kind, rng, max_tilt=np.pi / 4):
    """Cylinder, sphere or box with sizes spanning 'slides through the ring' to 'catches it'."""
    if kind == 'cylinder':
        prims = [Primitive('cylinder', (rng.uniform(0.2, 1.1), rng.uniform(1.0, 2.5)))]
    elif kind == 'sphere':
        prims = [Primitive('sphere', (rng.uniform(0.3, 1.2),))]
    elif kind == 'box':
        prims = [Primitive('box', (rng.uniform(0.15, 0.9), rng.uniform(0.15, 0.9), rng.uniform(0.4, 1.2)))]
    else:
        raise ValueError(f'{kind!r} is not a training body ({TRAIN_KINDS})')
    return BodySpec(kind, prims, orientation=random_orientation(rng, max_tilt))


def sample_unseen_body(kind, rng, max_tilt=np.pi / 6):
    """The paper's evaluation-only shapes: two boxes joined diagonally, and a T."""
    if kind == 'diagonal_boxes':
        half = np.array([rng.uniform(0.2, 0.5), rng.uniform(0.2, 0.5), rng.uniform(0.3, 0.6)])
        shift = half * np.array([1.0, 1.0, 1.6]) * rng.uniform(0.8, 1.1)
        prims = [Primitive('box', tuple(half), tuple(-shift / 2)), Primitive('box', tuple(half), tuple(shift / 2))]
    elif kind == 't_shape':
        stem = (rng.uniform(0.15, 0.35), rng.uniform(0.15, 0.35), rng.uniform(0.6, 1.0))
        bar = (rng.uniform(0.6, 1.2), rng.uniform(0.15, 0.35), rng.uniform(0.12, 0.25))
        # The bar sits on top of the stem, like an upright T.
        prims = [Primitive('box', stem), Primitive('box', bar, (0, 0, stem[2] + bar[2]))]
    else:
        raise ValueError(f'{kind!r} is not an unseen body ({UNSEEN_KINDS})')
    return BodySpec(kind, prims, orientation=random_orientation(rng, max_tilt))


def _along_x():
    return tuple(geometry.quat_from_axis_angle((0, 1, 0), np.pi / 2))


def head_parts(opening_radius_m, ears=True):
    """Adult manikin head in metres (face towards +x, z up, origin at the skull centre), normalised.
    ``ears=False`` leaves the ears out: rigid, they stand 3 cm out at exactly the ears' target level, where
    a tight knit folds real ears flat (a scene says which it needs)."""
    s = 1.0 / opening_radius_m
    parts = [Primitive('ellipsoid', (0.100 * s, 0.080 * s, 0.120 * s))]                 # skull
    if ears:
        parts += [Primitive('ellipsoid', (0.012 * s, 0.030 * s, 0.034 * s), (0.0, 0.081 * s, -0.01 * s)),
                  Primitive('ellipsoid', (0.012 * s, 0.030 * s, 0.034 * s), (0.0, -0.081 * s, -0.01 * s))]
    parts += [
        Primitive('ellipsoid', (0.025 * s, 0.014 * s, 0.026 * s), (0.094 * s, 0.0, -0.02 * s)),  # nose
        Primitive('cylinder', (0.055 * s, 0.17 * s), (-0.01 * s, 0.0, -0.175 * s)),              # neck
    ]
    return parts


HEAD_EARS_Z_M = -0.01          # ear height in the head frame (the head task's target depth)
HEAD_TOP_Z_M = 0.12


def hand_parts(opening_radius_m):
    """Open palm in metres: fingers along +x, palm facing -z, origin at the palm centre, normalised."""
    s = 1.0 / opening_radius_m
    along_x = _along_x()
    parts = [Primitive('box', (0.045 * s, 0.042 * s, 0.014 * s))]                           # palm
    for y, length in ((0.031, 0.060), (0.011, 0.072), (-0.010, 0.068), (-0.030, 0.052)):   # 4 fingers
        parts.append(Primitive('capsule', (0.009 * s, length * s), ((0.045 + length / 2 + 0.004) * s, y * s, 0.0),
                               along_x))
    thumb_dir = geometry.quat_multiply(geometry.quat_from_axis_angle((0, 0, 1), np.deg2rad(50)), along_x)
    parts.append(Primitive('capsule', (0.011 * s, 0.045 * s), (0.030 * s, 0.060 * s, 0.0), tuple(thumb_dir)))  # thumb
    parts.append(Primitive('cylinder', (0.029 * s, 0.22 * s), (-0.150 * s, 0.0, 0.0), along_x))  # wrist + forearm
    return parts


HAND_FINGERTIP_X_M = 0.125     # middle finger tip in the hand frame
HAND_WRIST_X_M = -0.045


def head_body(opening_radius_m, position=(0, 0, 0), orientation=(0, 0, 0, 1), ears=True):
    return BodySpec('head', head_parts(opening_radius_m, ears), tuple(position), tuple(orientation))


def hand_body(opening_radius_m, position=(0, 0, 0), orientation=(0, 0, 0, 1)):
    return BodySpec('hand', hand_parts(opening_radius_m), tuple(position), tuple(orientation))


def mesh_body(path, scale=1.0, position=(0, 0, 0), orientation=(0, 0, 0, 1), concave=True, collision='decomposed'):
    if collision not in meshio.COLLISION_MODES:
        raise ValueError(f'unknown mesh collision {collision!r}; choose from {", ".join(meshio.COLLISION_MODES)}')
    return BodySpec('mesh', [], tuple(position), tuple(orientation), mesh_path=str(path), mesh_scale=scale,
                    concave=concave, mesh_collision=collision)


def sample_body(kind, rng):
    if kind in TRAIN_KINDS:
        return sample_training_body(kind, rng)
    if kind in UNSEEN_KINDS:
        return sample_unseen_body(kind, rng)
    raise ValueError(f'cannot sample random {kind!r} bodies')
