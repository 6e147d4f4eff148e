"""The closed-loop environment (docs/architecture.md): a scene's body and opening in PyBullet, driven by
gripper targets, observed as ground-truth point clouds or rendered RGB-D. Normalised units throughout,
except CameraFrame (metres)."""

import numpy as np

from garment_insertion_ros.sim import bodies, camera, geometry
from garment_insertion_ros.sim.ring import opposite_column
from garment_insertion_ros.sim.scene import Scene, load_scene
from garment_insertion_ros.sim.world import ClothWorld, InjectedForce, MoveResult

StepResult = MoveResult     # blowup, sim_steps, settle_steps, settled, max_strain, contacts


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def sample_forces(spec, ring, held_columns, rng):
    count = int(rng.integers(spec.count[0], spec.count[1] + 1))
    free = [n for n in range(ring.nodes) if n % ring.columns not in held_columns]
    forces = []
    for _ in range(count):
        direction = _unit(np.asarray(spec.direction, float) + spec.direction_spread * rng.normal(size=3))
        forces.append(InjectedForce(int(free[rng.integers(len(free))]),
                                    tuple(float(v) for v in direction * rng.uniform(*spec.magnitude))))
    return forces


class InsertionEnv:
    def __init__(self, scene):
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.world = None
        self._body_points = bodies.surface_points(self.scene.body, self.scene.body_points, seed=0)
        self._rng = np.random.default_rng(0)
        self.forces = []

    def reset(self, seed=0):
        """Rebuild the world, grasp two opposite ring columns and place the grippers at a seeded start.
        Returns the first observation as a dict (opening, body, grippers)."""
        self.close()
        scene, start = self.scene, self.scene.grippers
        rng = np.random.default_rng(seed)
        self._rng = rng
        normal = _unit(start.opening_normal)
        spin = np.deg2rad(rng.uniform(-start.rotation_variation_deg, start.rotation_variation_deg))
        grasp = geometry.transform_points([start.grasp_direction], (0, 0, 0),
                                          geometry.quat_from_axis_angle(normal, spin))[0]
        centre = np.asarray(start.centre, float) + rng.uniform(-start.position_variation,
                                                               start.position_variation, 3)
        # Ring frame: x towards the grasped column (so column `grasp_column` sits on the grasp direction).
        column_angle = 2 * np.pi * start.grasp_column / scene.ring.columns
        frame = geometry.frame_quat(grasp, normal)
        orientation = geometry.quat_multiply(frame, geometry.quat_from_axis_angle((0, 0, 1), -column_angle))
        held = {start.grasp_column % scene.ring.columns, opposite_column(scene.ring, start.grasp_column)}
        self.forces = sample_forces(scene.forces, scene.ring, held, rng)
        self.world = ClothWorld(scene.ring, scene.sim, scene.body, tuple(centre), tuple(orientation),
                                start.grasp_column, forces=self.forces)
        self.world.settle(start.settle_steps)
        return {'opening': self.opening_points(), 'body': self.body_points(), 'grippers': self.gripper_positions()}

    def _require(self):
        if self.world is None:
            raise RuntimeError('call reset(seed) first')
        return self.world

    def opening_points(self):
        return self._require().opening_points()

    def body_points(self):
        return self._body_points.astype(np.float64)

    def gripper_positions(self):
        return self._require().gripper_positions()

    @property
    def gripper_indices(self):
        return np.array(self._require().gripper_columns, np.int32)

    def node_positions(self):
        return self._require().node_positions()

    def move_grippers(self, targets):
        """Kinematic move of both grippers to ``targets`` (2, 3), then settle: a StepResult."""
        return self._require().move_grippers(np.asarray(targets, float).reshape(2, 3))

    def release(self, which=(0, 1)):
        self._require().release(which)

    def render(self, rng=None):
        """The scene camera's frame; depth noise and dropout from ``rng`` (default: the episode's generator)."""
        world = self._require()
        return camera.render(world.client, self.scene.camera, self.scene.scale, camera.classes_for(world),
                             rng=self._rng if rng is None else rng)

    def close(self):
        if self.world is not None:
            self.world.close()
            self.world = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


__all__ = ['InsertionEnv', 'StepResult', 'sample_forces']
