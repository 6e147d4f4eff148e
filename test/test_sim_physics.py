"""Real-physics checks of the ring cloth (small sizes, short settles)."""
import numpy as np
import pytest

from garment_insertion_ros.sim import bodies
from garment_insertion_ros.sim.primitives import Primitive
from garment_insertion_ros.sim.ring import RingParams, column_vertices
from garment_insertion_ros.sim.world import ClothWorld, InjectedForce, SimParams, hanging_template, place_template

RING = RingParams()          # the default 32 x 4 ring
SIM = SimParams()


@pytest.fixture(scope='module')
def template():
    return hanging_template(RING, SIM)


def held_world(template, centre, body=None, forces=(), column=0):
    nodes, position, orientation = place_template(template, RING, column, centre, 0.0)
    return ClothWorld(RING, SIM, body, position, orientation, column, nodes, forces)


def test_held_ring_hangs_below_the_grippers_and_follows_them(template):
    with held_world(template, (0.0, 0.0, 2.0)) as world:
        world.settle(200)
        grippers = world.gripper_positions()
        opening = world.opening_points()
        assert np.allclose(grippers[:, 2], 2.0)
        quarter_turn = opening[[8, 24], 2]      # the points farthest from both grippers
        assert np.all(quarter_turn < 2.0 - 0.3), 'the free part of the ring sags under gravity'
        assert np.all(opening[:, 2] <= 2.0 + 0.02)
        before = opening.mean(axis=0)
        for _ in range(3):
            result = world.move_grippers(world.gripper_positions() + (0.3, 0.0, 0.0))
            assert not result.blowup
        shift = world.opening_points().mean(axis=0) - before
        assert shift[0] == pytest.approx(0.9, abs=0.1)
        assert abs(shift[1]) < 0.1 and abs(shift[2]) < 0.1
        assert np.allclose(world.gripper_positions() - grippers, (0.9, 0.0, 0.0), atol=1e-6)


def _encloses(polygon_xy, point_xy):
    """Winding-number test: is the point inside the closed polygon?"""
    d = polygon_xy - point_xy
    angles = np.arctan2(d[:, 1], d[:, 0])
    turn = np.diff(np.concatenate([angles, angles[:1]]))
    turn = (turn + np.pi) % (2 * np.pi) - np.pi
    return abs(turn.sum()) > np.pi


def test_ring_slides_down_around_a_small_cylinder(template):
    cylinder = bodies.BodySpec('cylinder', [Primitive('cylinder', (0.3, 2.0))])   # top at z = 1
    with held_world(template, (0.0, 0.0, 2.0), cylinder) as world:
        contact_seen = False
        for _ in range(8):
            result = world.move_grippers(world.gripper_positions() + (0.0, 0.0, -0.3))
            assert not result.blowup
            contact_seen |= result.contacts > 0
        opening = world.opening_points()
        assert opening[:, 2].max() < 1.0, 'the whole opening went below the cylinder top'
        assert _encloses(opening[:, :2], np.zeros(2)), 'and it is around the cylinder'


def test_sphere_larger_than_the_ring_catches_it(template):
    sphere = bodies.BodySpec('sphere', [Primitive('sphere', (1.3,))])    # girth 2.6 pi > ring perimeter 2 pi
    with held_world(template, (0.0, 0.0, 2.2), sphere) as world:
        world.release()
        for _ in range(5):
            world.settle(200)
        nodes = world.node_positions()
        assert world.contact_count() > 0, 'the ring rests on the sphere'
        assert nodes[:, 2].min() > 0.0, 'it drapes and stays above the sphere centre'
        assert np.linalg.norm(nodes, axis=1).min() > 1.3 - 0.1, 'and does not pass through it'
        assert world.max_strain() < SIM.strain_limit


def test_released_ring_falls(template):
    with held_world(template, (0.0, 0.0, 2.0)) as world:
        world.settle(100)
        z_before = world.node_positions()[:, 2].mean()
        world.release()
        world.advance(150)
        assert world.node_positions()[:, 2].mean() < z_before - 0.3


def test_force_injection_pushes_the_node_along_the_force(template):
    node = column_vertices(RING, 8)[1]        # a free node a quarter turn from the grippers
    outcomes = {}
    for name, force in (('none', (0.0, 0.0, 0.0)), ('x', (0.3, 0.0, 0.0)), ('up', (0.0, 0.0, 0.3))):
        with held_world(template, (0.0, 0.0, 2.0), forces=[InjectedForce(node, force)]) as world:
            world.advance(400)
            outcomes[name] = world.node_positions()[node]
    push_x = outcomes['x'] - outcomes['none']
    push_up = outcomes['up'] - outcomes['none']
    assert push_x[0] > 0.02 and push_x[0] > 2 * abs(push_x[1])
    assert push_up[2] > 0.02


def test_injected_force_on_a_held_node_is_refused(template):
    with pytest.raises(ValueError):
        held_world(template, (0, 0, 2), forces=[InjectedForce(column_vertices(RING, 0)[0], (0, 0, 1))])


def test_strain_reveals_a_blown_up_state(template):
    with held_world(template, (0.0, 0.0, 2.0)) as world:
        nodes = world.node_positions()
        assert world.max_strain(nodes) < SIM.strain_limit
        stretched = nodes * 1.5
        assert world.max_strain(stretched) > SIM.strain_limit
        nodes[3] = np.nan
        assert world.max_strain(nodes) == float('inf')


def test_ring_rests_on_a_user_mesh_body(template, tmp_path):
    from garment_insertion_ros.sim import meshio
    sphere = bodies.BodySpec('sphere', [Primitive('sphere', (1.0,))])
    vertices, triangles, _ = sphere.world_mesh()
    path = tmp_path / 'ball.obj'
    meshio.write_obj(path, vertices, triangles)
    ball = bodies.mesh_body(path, scale=1.3)      # concave triangle-mesh collision
    with held_world(template, (0.0, 0.0, 2.2), ball) as world:
        world.release()
        world.advance(600)
        nodes = world.node_positions()
        assert world.contact_count() > 0 and nodes[:, 2].min() > 0.0
        assert np.linalg.norm(nodes, axis=1).min() > 1.25
