"""The closed-loop environment (docs/architecture.md): a scene's body and opening in PyBullet, driven by
gripper targets, observed as ground-truth point clouds or rendered RGB-D. Normalised units throughout,
except CameraFrame (metres).

The body may move (sim/body_motion.py): the scene's ``motion:`` section, ``InsertionEnv(scene, motion=...)``
or ``set_motion``. Its clock starts at the first observation (the end of ``reset``) and runs with the
simulated time of every step (gripper moves and settling), or, with ``body_clock='external'``, only as far as
``world.kinematic_body.schedule`` takes it (the fake robot drives it with robot time).
"""
import contextlib
import dataclasses

import numpy as np

from garment_insertion_ros.sim import bodies, body_motion, camera, geometry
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


def _motion_spec(motion, default):
    if motion is None:
        return default
    if isinstance(motion, body_motion.MotionSpec):
        return motion
    return body_motion.MotionSpec.from_dict(motion)


class InsertionEnv:
    """``motion``: a MotionSpec, a ``motion:``-style dict or a profile name (None: the scene's own).
    ``body_clock``: 'sim' (the body moves with simulated time) or 'external' (see the module docstring)."""

    def __init__(self, scene, motion=None, body_clock='sim'):
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        if body_clock not in ('sim', 'external'):
            raise ValueError(f"body_clock must be 'sim' or 'external', got {body_clock!r}")
        self.body_clock = body_clock
        self.motion_spec = _motion_spec(motion, self.scene.motion)
        self.motion = None              # the episode's BodyMotion (from reset)
        self.world = None
        self._body_points = bodies.surface_points(self.scene.body, self.scene.body_points, seed=0)
        self._rng = np.random.default_rng(0)
        self._seed = 0
        self._start_steps = 0           # world steps at the first observation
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
        self._seed = int(seed)
        self._start_steps = self.world.steps
        self._start_motion()
        return {'opening': self.opening_points(), 'body': self.body_points(), 'grippers': self.gripper_positions()}

    # ---- the body's motion ------------------------------------------------------------------------------
    def _start_motion(self):
        self.motion = body_motion.motion_for_scene(self.motion_spec, self.scene, seed=self._seed)
        self.world.kinematic_body.set_motion(self.motion, self.body_clock)

    def set_motion(self, profile=None, speed=None, **params):
        """Switch the body's motion (``profile`` name or a MotionSpec, ``speed`` and MotionSpec keywords).
        It applies to every later reset and, mid-episode, at once: the new motion starts from where the
        body is now, its clock at 0."""
        if isinstance(profile, body_motion.MotionSpec):
            self.motion_spec = profile
        else:
            self.motion_spec = self.motion_spec.with_overrides(profile, speed, **params)
        if self.world is not None:
            self._start_motion()
        return self.motion_spec

    @property
    def sim_time(self):
        """Simulated seconds since the first observation of the episode."""
        return (self._require().steps - self._start_steps) * self.scene.sim.time_step

    @property
    def body_time(self):
        """The body clock (s) of its current motion (with body_clock 'sim': simulated time since it was set)."""
        return self._require().kinematic_body.time

    def body_displacement(self):
        """(4, 4) rigid transform from the body's rest pose (the scene's) to where it is now: rest points p
        are now at ``R p + t`` (normalised units)."""
        return self._require().kinematic_body.displacement()

    def body_pose(self):
        """(4, 4) world_T_body: the body frame (the scene's body position and orientation) where it is now."""
        spec = self.scene.body
        rest = np.eye(4)
        rest[:3, :3] = geometry.quat_to_matrix(spec.orientation)
        rest[:3, 3] = spec.position
        return self.body_displacement() @ rest

    def body_velocity(self):
        """(linear (3,), angular (3,)) velocity of the body now: its centre (the body position) in normalised
        units per simulated second and the angular velocity in rad/s, world frame. Zero when static."""
        world = self._require()
        driver = world.kinematic_body
        if driver.motion is None:
            return np.zeros(3), np.zeros(3)
        # A central difference of the body clock; with body_clock 'external' its rate is set from outside,
        # so this is the velocity along the motion's own time (the fake robot: robot time).
        before = driver.displacement(driver.time - 0.5e-3)
        after = driver.displacement(driver.time + 0.5e-3)
        return body_motion.twist_between(before, after, 1e-3, self.scene.body.position)

    def body_point_velocities(self):
        """(N_b, 3) velocity of every body surface point now (normalised units per simulated second)."""
        linear, angular = self.body_velocity()
        centre = body_motion.transform(self.body_displacement(), self.scene.body.position)
        return linear + np.cross(angular, self.body_points() - centre)

    def body_spec(self):
        """The scene's BodySpec placed where the body is now (``within`` and ``world_primitives`` use it)."""
        spec = self.scene.body
        displacement = self.body_displacement()
        position = body_motion.transform(displacement, spec.position)
        orientation = geometry.quat_multiply(geometry.matrix_to_quat(displacement[:3, :3]), spec.orientation)
        return dataclasses.replace(spec, position=tuple(position), orientation=tuple(orientation))

    def _require(self):
        if self.world is None:
            raise RuntimeError('call reset(seed) first')
        return self.world

    def opening_points(self):
        return self._require().opening_points()

    def body_points(self):
        """(N_b, 3) body surface points where the body is now (the rest cloud before the first reset)."""
        rest = self._body_points.astype(np.float64)
        if self.world is None:
            return rest
        displacement = self.body_displacement()
        return rest if np.array_equal(displacement, np.eye(4)) else body_motion.transform(displacement, rest)

    def gripper_positions(self):
        return self._require().gripper_positions()

    @property
    def gripper_indices(self):
        return np.array(self._require().gripper_columns, np.int32)

    def node_positions(self):
        return self._require().node_positions()

    def wait(self, seconds):
        """Let ``seconds`` of simulated time pass with the grippers held (the body goes on moving)."""
        world = self._require()
        world.advance(int(round(float(seconds) / self.scene.sim.time_step)))

    def move_grippers(self, targets):
        """Kinematic move of both grippers to ``targets`` (2, 3), then settle: a StepResult."""
        return self._require().move_grippers(np.asarray(targets, float).reshape(2, 3))

    def follow_grippers(self, targets):
        """The same move without waiting for the cloth to settle: the grippers follow a moving body, which keeps
        moving the cloth (waiting for it would take the moments the body is still in)."""
        return self._require().move_grippers(np.asarray(targets, float).reshape(2, 3), settle=False)

    def release(self, which=(0, 1)):
        self._require().release(which)

    def render(self, rng=None, before_garment=False, camera_spec=None):
        """The scene camera's frame (or ``camera_spec``'s, e.g. one of the scene's ``extra_cameras``); depth
        noise and dropout from ``rng`` (default: the episode's generator). ``before_garment``: of the body
        alone, where it is now (``body_alone``)."""
        rng = self._rng if rng is None else rng
        spec = self.scene.camera if camera_spec is None else camera_spec
        if before_garment:
            with self.body_alone() as (client, classes):
                return camera.render(client, spec, self.scene.scale, classes, rng=rng)
        world = self._require()
        return camera.render(world.client, spec, self.scene.scale, camera.classes_for(world), rng=rng)

    @contextlib.contextmanager
    def body_alone(self):
        """(PyBullet client, segmentation classes) of a world of its own with only the body, where it is now:
        what the camera saw before the robot brought the garment in (a body captured then is not cut short
        by the garment lying across its outline). Nothing in this environment changes."""
        import pybullet as p
        world = self._require()
        client = p.connect(p.DIRECT)
        try:
            ids = bodies.spawn(client, self.scene.body)
            for own, body in zip(ids, world.body_ids):
                position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
                p.resetBasePositionAndOrientation(own, position, orientation, physicsClientId=client)
            yield client, {i: camera.SEG_BODY for i in ids}
        finally:
            p.disconnect(client)

    def close(self):
        if self.world is not None:
            self.world.close()
            self.world = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


__all__ = ['InsertionEnv', 'StepResult', 'sample_forces']
