"""Body families (sim/families.py): seeded, at human sizes, each with the garments it wears, as scenes that
the simulator builds and the closed-loop evaluation runs by reference."""
import numpy as np
import pytest

from garment_insertion_ros.control.evaluate import resolve_scenarios, task_from_scene
from garment_insertion_ros.sim import bodies
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.families import (FAMILY_GARMENTS, family_scene, family_scene_dict, family_scene_ref,
                                                load_scene_ref, parse_family_ref, trial_scene_ref)

PAIRS = [(family, garment) for family, garments in FAMILY_GARMENTS.items() for garment in garments]


def metres(scene, count=600):
    return bodies.surface_points(scene.body, count, seed=0) * scene.scale


@pytest.mark.parametrize('family,garment', PAIRS)
def test_every_family_and_garment_builds_a_human_sized_scene(family, garment):
    scene = family_scene(family, garment, seed=3)
    points = metres(scene)
    extent = points.max(axis=0) - points.min(axis=0)
    assert 0.15 < extent.max() < 0.75               # a head, a hand with its forearm, a lower leg: metres
    assert scene.garment.kind == garment and scene.garment.permitted_strain > 0
    task = task_from_scene(scene, f'{family}_{garment}')
    depth = task.frame.depth(points / scene.scale)
    # depth 0 is the body's tip (nothing of the body before it), the target lies on the body
    assert depth.min() > -0.05 and 0 < task.target_depth < depth.max()
    start = np.asarray(scene.grippers.centre)
    assert task.frame.depth(start[None])[0] < depth.min()          # the grippers start before the tip


def test_bodies_are_seeded_and_vary_between_seeds():
    one, again, other = (family_scene_dict('head', 'gown', s) for s in (5, 5, 6))
    assert one == again
    assert one['body'] != other['body']
    kinds = {family_scene_dict('hand', 'sleeve', s)['family']['hand'] for s in range(12)}
    hair = {family_scene_dict('head', 'scarf', s)['family']['hair'] for s in range(12)}
    assert kinds == {'open', 'fist'} and hair == {'none', 'bun', 'ponytail'}


def test_the_head_turns_and_tilts_and_the_task_axis_follows_it():
    axes = np.array([task_from_scene(family_scene('head', 'gown', s), 'h').axis_direction for s in range(8)])
    assert np.all(axes[:, 2] < -0.9) and np.ptp(axes[:, 0]) > 0.05     # about downwards, never all the same


def test_references_resolve_to_family_scenes_and_scene_files():
    assert parse_family_ref(family_scene_ref('leg', 'trouser', 12)) == ('leg', 'trouser', 12)
    assert trial_scene_ref('family:leg/trouser', 12) == 'family:leg/trouser/12'
    assert trial_scene_ref('gown_head', 12) == 'gown_head'
    assert load_scene_ref('family:leg/trouser/12').name == 'leg_trouser'
    assert load_scene_ref('gown_head').name == 'gown_head'
    assert resolve_scenarios('all', family='hand') == [('hand_sleeve', 'family:hand/sleeve'),
                                                        ('hand_jacket', 'family:hand/jacket')]
    assert len(resolve_scenarios('all', family='all')) == len(PAIRS)
    with pytest.raises(ValueError, match='unknown body family'):
        resolve_scenarios('all', family='tail')
    with pytest.raises(ValueError, match='wears'):
        family_scene('head', 'trouser', 0)


@pytest.mark.parametrize('family,garment', [('head', 'scarf'), ('leg', 'stiff_ring')])
def test_family_scene_runs_in_the_simulator(family, garment):
    with InsertionEnv(family_scene(family, garment, seed=1)) as env:
        first = env.reset(seed=1)
        assert np.all(np.isfinite(first['opening']))
        step = env.move_grippers(first['grippers'] + 0.3 * np.asarray(env.scene.task.axis_direction))
        assert not step.blowup and step.max_strain < env.scene.sim.strain_limit
