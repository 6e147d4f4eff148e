"""Bodies: primitive/compound/mesh shapes and their uniform-density surface point clouds."""
import struct

import numpy as np
import pybullet as p
import pytest

from garment_insertion_ros.sim import bodies, meshio
from garment_insertion_ros.sim.primitives import Primitive, contains


def nearest_neighbour_spacing(points):
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def test_sphere_points_lie_on_the_surface_evenly_spaced():
    sphere = bodies.BodySpec('sphere', [Primitive('sphere', (0.8,))], position=(1.0, 2.0, 3.0))
    points = bodies.surface_points(sphere, 300, seed=1)
    assert points.shape == (300, 3) and points.dtype == np.float32
    radii = np.linalg.norm(points - (1.0, 2.0, 3.0), axis=1)
    assert np.allclose(radii, 0.8, atol=1e-5)          # projected from the facets onto the sphere
    spacing = nearest_neighbour_spacing(points)
    assert spacing.std() / spacing.mean() < 0.25, 'farthest-point thinning gives even spacing'
    random = np.random.default_rng(0).normal(size=(300, 3))
    random = 0.8 * random / np.linalg.norm(random, axis=1, keepdims=True)
    plain = nearest_neighbour_spacing(random)
    assert spacing.std() / spacing.mean() < 0.6 * plain.std() / plain.mean()


def test_box_density_is_uniform_over_faces_of_different_area():
    box = bodies.BodySpec('box', [Primitive('box', (1.0, 0.5, 0.25))])
    points = bodies.surface_points(box, 700, seed=0)
    big = np.sum(np.isclose(np.abs(points[:, 2]), 0.25, atol=1e-5))     # the two 2 x 1 faces
    small = np.sum(np.isclose(np.abs(points[:, 1]), 0.5, atol=1e-5))   # the two 2 x 0.5 faces
    assert big / small == pytest.approx(2.0, rel=0.2)


@pytest.mark.parametrize('make', [lambda: bodies.head_body(0.1), lambda: bodies.hand_body(0.075)])
def test_compound_bodies_have_no_points_hidden_inside_other_parts(make):
    body = make()
    points = bodies.surface_points(body, 400, seed=0)
    assert len(points) == 400
    for part in body.world_primitives():
        assert not np.any(contains(part, points, tolerance=1e-3))


def test_head_and_hand_parts_are_all_present():
    head = bodies.head_body(0.1)
    assert [p.kind for p in head.primitives] == ['ellipsoid', 'ellipsoid', 'ellipsoid', 'ellipsoid', 'cylinder']
    hand = bodies.hand_body(0.1)
    kinds = [p.kind for p in hand.primitives]
    assert kinds.count('capsule') == 5 and kinds[0] == 'box' and kinds[-1] == 'cylinder'
    # Normalised by the opening radius: a bigger opening means a smaller normalised head.
    assert bodies.head_body(0.2).primitives[0].size[0] == pytest.approx(head.primitives[0].size[0] / 2)
    # Without the ears (the scarf scene): skull, nose and neck unchanged, nothing sticks out at the sides.
    earless = bodies.head_body(0.1, ears=False)
    assert [p.kind for p in earless.primitives] == ['ellipsoid', 'ellipsoid', 'cylinder']
    assert earless.primitives[0] == head.primitives[0] and earless.primitives[1:] == head.primitives[3:]
    from garment_insertion_ros.sim.scene import load_scene
    assert len(load_scene('scarf_head').body.primitives) == 3 and len(load_scene('gown_head').body.primitives) == 5


def test_random_bodies_cover_the_paper_shapes_and_roundtrip():
    rng = np.random.default_rng(0)
    for kind in bodies.TRAIN_KINDS + bodies.UNSEEN_KINDS:
        body = bodies.sample_body(kind, rng)
        assert body.kind == kind and bodies.BODY_KINDS[body.kind_code] == kind
        again = bodies.BodySpec.from_dict(body.to_dict())
        np.testing.assert_allclose(bodies.surface_points(again, 64, seed=3), bodies.surface_points(body, 64, seed=3))
    t_shape = bodies.sample_unseen_body('t_shape', rng)
    assert len(t_shape.primitives) == 2


def test_within_detects_points_inside_and_near_the_body():
    box = bodies.BodySpec('box', [Primitive('box', (0.5, 0.5, 0.5))])
    mask = box.within(np.array([[0, 0, 0], [0.55, 0, 0], [0.8, 0, 0]]), margin=0.1)
    assert mask.tolist() == [True, True, False]


def _cube_triangles():
    vertices = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    tris = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                     (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])
    return vertices, tris


def test_user_obj_and_stl_meshes_with_pose_and_scale(tmp_path):
    vertices, tris = _cube_triangles()
    obj = tmp_path / 'cube.obj'
    meshio.write_obj(obj, vertices, tris)
    stl = tmp_path / 'cube.stl'
    with open(stl, 'wb') as f:
        f.write(b'\0' * 80 + struct.pack('<I', len(tris)))
        for t in tris:
            f.write(struct.pack('<3f', 0, 0, 0) + vertices[t].astype('<f4').tobytes() + b'\0\0')
    for path in (obj, stl):
        body = bodies.mesh_body(path, scale=0.5, position=(0, 0, 2))
        points = bodies.surface_points(body, 200, seed=0)
        local = points - (0, 0, 2)
        assert np.allclose(np.abs(local).max(axis=1), 0.5, atol=1e-5), f'{path.suffix}: points on the cube faces'
        client = p.connect(p.DIRECT)
        try:
            ids = bodies.spawn(client, body)
            lo, hi = p.getAABB(ids[0], physicsClientId=client)
            assert np.allclose(lo, (-0.5, -0.5, 1.5), atol=0.05) and np.allclose(hi, (0.5, 0.5, 2.5), atol=0.05)
        finally:
            p.disconnect(client)


def test_meshes_reach_pybullet_as_exact_obj_files_named_by_content():
    """Spawned meshes go through .obj files (PyBullet keeps every vertex-list shape for the life of the
    process); the file holds the exact doubles, and the same mesh maps to the same file."""
    vertices = np.array([[0.1, 0.2, 1 / 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    triangles = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
    path = meshio.cached_obj(vertices, triangles)
    assert meshio.cached_obj(vertices.copy(), triangles) == path
    assert meshio.cached_obj(vertices * 2, triangles) != path
    loaded_vertices, loaded_triangles = meshio.load_mesh(path)
    np.testing.assert_array_equal(loaded_vertices, vertices)
    np.testing.assert_array_equal(loaded_triangles, triangles)
    head = bodies.head_body(0.1)
    client = p.connect(p.DIRECT)
    try:
        ids = bodies.spawn(client, head)
        assert len(ids) == len(head.world_primitives())
        shapes = [p.getVisualShapeData(i, physicsClientId=client)[0] for i in ids]
        meshes = [s for s in shapes if s[2] == p.GEOM_MESH]
        assert len(meshes) == 4 and all(s[4].decode().endswith('.obj') for s in meshes)   # skull, ears, nose
    finally:
        p.disconnect(client)
