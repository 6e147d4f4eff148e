"""User meshes collide through a stand-in made once and cached (sim/meshio.collision_mesh): a simplified
mesh or convex hulls of it, with the surface error between the two reported."""
import numpy as np
import pybullet as p
import pytest

from garment_insertion_ros.sim import bench, bodies, meshio
from garment_insertion_ros.sim.families import family_scene
from garment_insertion_ros.sim.primitives import Primitive


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv('GIR_MESH_CACHE', str(tmp_path / 'cache'))


def dense_sphere(tmp_path, radius=0.1, triangles=20000):
    spec = bodies.BodySpec('sphere', [Primitive('sphere', (radius,))])
    vertices, tris = bench.subdivided_body_mesh(spec, triangles)
    path = tmp_path / 'sphere.obj'
    meshio.write_obj(path, vertices, tris)
    return path, len(tris)


def u_shape(tmp_path):
    """A closed U (three boxes, their faces merged into one soup): concave, so one hull cannot fit it."""
    spec = bodies.BodySpec('compound', [Primitive('box', (0.5, 0.1, 0.1), (0, 0, 0)),
                                        Primitive('box', (0.1, 0.1, 0.4), (-0.4, 0, 0.5)),
                                        Primitive('box', (0.1, 0.1, 0.4), (0.4, 0, 0.5))])
    vertices, tris, _ = spec.world_mesh()
    path = tmp_path / 'u.obj'
    meshio.write_obj(path, vertices, tris)
    return path


def test_a_dense_mesh_is_simplified_once_then_read_from_the_cache(tmp_path):
    path, count = dense_sphere(tmp_path)
    assert count > 10000
    first = meshio.collision_mesh(str(path), 'simplified', max_triangles=800)
    assert not first.cached and first.source_triangles == count and first.triangles <= 800
    assert not first.convex and len(first.parts) == 1
    assert first.error['max'] < 0.05 * 0.1 and first.error['mean'] <= first.error['p95'] <= first.error['max']
    again = meshio.collision_mesh(str(path), 'simplified', max_triangles=800)
    assert again.cached and again.error == first.error
    np.testing.assert_allclose(again.parts[0][0], first.parts[0][0])
    assert 'cached' in again.describe(0.13, ' m')


def test_a_concave_mesh_is_decomposed_into_convex_hulls_close_to_it(tmp_path):
    path = u_shape(tmp_path)
    stand_in = meshio.collision_mesh(str(path), 'decomposed')
    assert stand_in.convex and len(stand_in.parts) >= 3            # the base and the two arms at least
    assert stand_in.error['p95'] < 0.05                              # metres here: the U is 1 m wide
    exact = meshio.collision_mesh(str(path), 'exact')
    assert exact.error['max'] < 1e-6 and exact.triangles == 36
    with pytest.raises(ValueError, match='collision mode'):
        meshio.collision_mesh(str(path), 'voxels')


def test_spawned_mesh_bodies_collide_through_their_stand_in(tmp_path):
    path = u_shape(tmp_path)
    client = p.connect(p.DIRECT)
    try:
        hulls = bodies.spawn(client, bodies.mesh_body(path, collision='decomposed'))
        assert len(hulls) == len(meshio.collision_mesh(str(path), 'decomposed').parts)
        assert len(bodies.spawn(client, bodies.mesh_body(path, collision='exact'))) == 1
        assert len(bodies.spawn(client, bodies.mesh_body(path, concave=False))) == 1
    finally:
        p.disconnect(client)
    with pytest.raises(ValueError, match='mesh collision'):
        bodies.mesh_body(path, collision='voxels')


def test_bench_writes_a_built_in_body_as_a_mesh_on_its_surface(tmp_path):
    scene = family_scene('hand', 'jacket', seed=2)
    variant, count = bench.mesh_variant(scene, 4000, 'simplified', str(tmp_path))
    assert count >= 4000 and variant.body.mesh_path and variant.body.mesh_collision == 'simplified'
    vertices, _ = meshio.load_mesh(variant.body.mesh_path)
    # every vertex lies on the surface of one of the primitives (moved onto the exact curved surface)
    from garment_insertion_ros.sim.primitives import contains
    placed = scene.body.primitives           # the mesh is in the body frame, like the primitives
    outside_all = np.ones(len(vertices), bool)
    for prim in placed:
        outside_all &= ~contains(prim, vertices, tolerance=-1e-3)
    assert not outside_all.any()


def test_simplification_keeps_every_piece_of_a_body():
    """A hand written as separate closed pieces (palm, fingers, forearm): decimated together, open3d lost
    the forearm; each piece is decimated on its own."""
    scene = family_scene('hand', 'jacket', seed=2)
    vertices, triangles = bench.subdivided_body_mesh(scene.body, 20000)
    simple_v, simple_t = meshio.simplify_mesh(vertices, triangles, 1000)
    assert len(simple_t) < 0.1 * len(triangles)
    extent = np.ptp(vertices, axis=0).max()
    np.testing.assert_allclose(simple_v.min(axis=0), vertices.min(axis=0), atol=0.02 * extent)
    np.testing.assert_allclose(simple_v.max(axis=0), vertices.max(axis=0), atol=0.02 * extent)
    assert meshio.surface_error(vertices, triangles, [(simple_v, simple_t)], False)['p95'] < 0.02 * extent
