"""Scenes, the closed-loop environment and the synthetic RGB-D camera."""
import numpy as np
import pytest

from garment_insertion_ros.sim import bodies, camera
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import available_scenes, load_scene, scene_from_dict
from garment_insertion_ros.sim.world import SEG_BODY, SEG_GARMENT

SCENARIOS = ('gown_head', 'scarf_head', 'sleeve_hand', 'jacket_hand')


def test_all_scenarios_load_with_a_complete_task():
    assert set(SCENARIOS) | {'train_cylinder'} <= set(available_scenes())
    for name in SCENARIOS:
        scene = load_scene(name)
        assert scene.name == name and scene.scale > 0
        assert np.linalg.norm(scene.task.axis_direction) == pytest.approx(1.0)
        assert scene.task.target_depth > 0 and scene.task.step_budget > 0
        assert scene.body.kind == ('head' if name.endswith('head') else 'hand')


def _girth_at(points, axis, height, band=0.05):
    """Perimeter of the convex hull of the body slice at ``height`` along ``axis`` (metres if scaled)."""
    near = points[np.abs(points[:, axis] - height) < band]
    plane = np.delete(near, axis, axis=1)
    plane = plane - plane.mean(axis=0)
    # The slice is star-shaped around its centre: the outline is the farthest point per angular bin.
    bins = ((np.arctan2(plane[:, 1], plane[:, 0]) + np.pi) / (2 * np.pi) * 36).astype(int) % 36
    outline = [plane[bins == b][np.argmax(np.linalg.norm(plane[bins == b], axis=1))]
               for b in range(36) if np.any(bins == b)]
    outline = np.asarray(outline)
    return np.sum(np.linalg.norm(outline - np.roll(outline, 1, axis=0), axis=1))


def test_openings_are_sized_like_the_real_garments_relative_to_each_other():
    scenes = {name: load_scene(name) for name in SCENARIOS}
    head_m = bodies.surface_points(bodies.head_body(1.0), 2000) # metres (scale 1)
    head_girth = _girth_at(head_m, 2, bodies.HEAD_EARS_Z_M, band=0.01)
    scarf_perimeter = 2 * np.pi * scenes['scarf_head'].scale
    gown_perimeter = 2 * np.pi * scenes['gown_head'].scale
    assert scarf_perimeter < head_girth < gown_perimeter, 'the scarf must stretch, the gown need not'
    assert scenes['sleeve_hand'].scale < scenes['jacket_hand'].scale, 'sleeve narrow, jacket wide'
    assert scenes['jacket_hand'].ring.bending_stiffness > 10 * scenes['sleeve_hand'].ring.bending_stiffness
    assert scenes['scarf_head'].ring.stretch_stiffness < scenes['gown_head'].ring.stretch_stiffness
    assert scenes['gown_head'].forces.count[0] > 0, 'the rest of the gown is force injection'


def test_env_reset_is_seeded_and_moves_follow_targets():
    env = InsertionEnv('jacket_hand')
    try:
        first = env.reset(seed=3)
        again = env.reset(seed=3)
        np.testing.assert_array_equal(first['opening'], again['opening'])
        other = env.reset(seed=4)
        assert not np.allclose(other['grippers'], first['grippers'])
        grippers = env.gripper_positions()
        assert np.linalg.norm(grippers[0] - grippers[1]) == pytest.approx(2.0, abs=1e-6)
        assert grippers[0, 2] > grippers[1, 2], 'hand scenes hold the opening above and below the hand'
        assert env.opening_points().shape == (32, 3) and env.body_points().shape == (512, 3)
        targets = grippers + np.array([[-0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]])
        result = env.move_grippers(targets)
        assert not result.blowup and result.sim_steps > 0
        np.testing.assert_allclose(env.gripper_positions(), targets, atol=1e-9)
        held = env.opening_points()[env.gripper_indices]
        np.testing.assert_allclose(held, targets, atol=0.02)
    finally:
        env.close()


def test_depth_back_projects_onto_the_rendered_body_and_garment():
    scene = load_scene('train_cylinder')
    scene.camera.depth_noise_m = 0.0
    scene.camera.dropout = 0.0
    env = InsertionEnv(scene)
    try:
        env.reset(seed=0)
        frame = env.render()
        fx, fy, cx, cy, width, height = frame.intrinsics
        assert (width, height) == (320, 240) and frame.rgb.shape == (240, 320, 3)
        assert fx == pytest.approx(160 / np.tan(np.deg2rad(35)))
        points_m, classes = camera.back_project(frame)
        points = points_m / scene.scale
        body = points[classes == SEG_BODY]
        garment = points[classes == SEG_GARMENT]
        assert len(body) > 200 and len(garment) > 200
        # Body pixels lie on the cylinder surface: inside it grown by a little, outside it shrunk by a little.
        assert np.mean(scene.body.within(body, 0.03)) > 0.98
        shrunk = bodies.BodySpec('cylinder', [bodies.Primitive('cylinder', (0.47, 1.94))])
        assert np.mean(shrunk.within(body, 0.0)) < 0.02
        nodes = env.node_positions()
        nearest = np.linalg.norm(garment[:, None] - nodes[None], axis=2).min(axis=1)
        assert np.percentile(nearest, 95) < 0.15, 'garment pixels sit on the ring mesh'
        # Colour segmentation works: the garment is red, the body blue.
        seg = frame.segmentation
        assert frame.rgb[seg == SEG_GARMENT][:, 0].mean() > 1.5 * frame.rgb[seg == SEG_GARMENT][:, 2].mean()
        assert frame.rgb[seg == SEG_BODY][:, 2].mean() > 1.5 * frame.rgb[seg == SEG_BODY][:, 0].mean()
    finally:
        env.close()


def test_depth_noise_and_dropout_are_applied():
    scene = load_scene('train_cylinder')
    scene.camera.depth_noise_m = 0.01
    scene.camera.dropout = 0.2
    with InsertionEnv(scene) as env:
        env.reset(seed=0)
        noisy = env.render()
    scene.camera.depth_noise_m = 0.0
    scene.camera.dropout = 0.0
    with InsertionEnv(scene) as env:
        env.reset(seed=0)
        clean = env.render()
    both = (noisy.depth > 0) & (clean.depth > 0)
    assert 0.1 < 1 - both.sum() / max(1, (clean.depth > 0).sum()) < 0.3
    assert np.std(noisy.depth[both] - clean.depth[both]) == pytest.approx(0.01, rel=0.2)


def test_scene_files_reject_unknown_keys_and_non_unit_radius():
    base = {'scale': 0.1, 'body': {'kind': 'sphere', 'size': [1.0]}}
    assert scene_from_dict(base).body.kind == 'sphere'
    with pytest.raises(ValueError, match='unknown'):
        scene_from_dict({**base, 'grippers': {'centre': [0, 0, 2], 'typo': 1}})
    with pytest.raises(ValueError, match='radius'):
        scene_from_dict({**base, 'opening': {'radius': 2.0}})


def test_head_scene_camera_above_sees_the_gown_and_the_head():
    with InsertionEnv('gown_head') as env:
        first = env.reset(seed=0)
        assert len(env.forces) >= 4, 'the rest of the gown acts through injected forces'
        assert first['opening'][:, 2].min() > first['body'][:, 2].max(), 'the gown starts above the head'
        frame = env.render()
        counts = np.bincount(frame.segmentation.ravel(), minlength=4)
        assert counts[SEG_GARMENT] > 300 and counts[SEG_BODY] > 300
        valid = frame.depth[frame.depth > 0]
        assert 0.25 < valid.min() and valid.max() < 1.5, 'L515-like working range, metres'


def test_user_mesh_scene_resolves_paths_next_to_the_scene_file(tmp_path):
    from garment_insertion_ros.sim import meshio
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    meshio.write_obj(tmp_path / 'tetra.obj', vertices, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    scene_file = tmp_path / 'my_scene.yaml'
    scene_file.write_text('scale: 0.1\nbody: {kind: mesh, path: tetra.obj, mesh_scale: 2.0, position: [0, 0, 1]}\n')
    scene = load_scene(str(scene_file))
    assert scene.name == 'my_scene' and scene.body.mesh_path == str(tmp_path / 'tetra.obj')
    points = bodies.surface_points(scene.body, 50)
    assert points[:, 2].min() >= 1.0 - 1e-6 and points[:, 2].max() <= 3.0 + 1e-6
