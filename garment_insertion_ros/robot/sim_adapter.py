"""The fake robot's only contact with the cloth simulator's API: opening a scene and stepping the cloth.

The fake robot needs finer control than ``InsertionEnv.move_grippers`` (a whole move, then an unbounded
settle): it moves the grippers a control period's worth at a time and settles in bounded chunks, through
the env's ClothWorld (``env.world``: ``move_grippers(targets, settle=False)`` and ``settle(max_steps)``).

A moving body (the scene's ``motion:`` or ``open_scene(..., motion=...)``) follows robot time, not the
simulator's: every tick ``begin_tick(robot_time, period)`` spreads the body's way to its pose at that robot
time over the tick's simulator steps (one control period's worth, ``period / time_step``), and ``end_tick()``
takes those steps itself when the arms and the cloth's settling did not (arms at rest), so the cloth keeps
being pushed while the body moves.
"""
import math

from garment_insertion_ros.robot.task_status import TaskMonitor


class ClothDriver:
    """Follow (move the grippers without settling) and settle a bounded number of steps."""

    def __init__(self, env):
        self.env = env
        self._episode_world = None       # the world the body clock below belongs to
        self._time_origin = 0.0          # robot time at which the episode's body motion started

    @property
    def body_moves(self):
        world = self.env.world
        return world is not None and world.kinematic_body.active

    def begin_tick(self, robot_time, period):
        """The body is to reach its pose at ``robot_time`` (s) by the end of this tick (robot time
        ``period`` long): its way there is spread over ``period / time_step`` simulator steps."""
        if not self.body_moves:
            return
        world = self.env.world
        if world is not self._episode_world:     # a new episode: its motion starts with this tick
            self._episode_world, self._time_origin = world, float(robot_time) - float(period)
        steps = max(1, int(math.ceil(float(period) / world.sim.time_step - 1e-9)))
        world.kinematic_body.schedule(float(robot_time) - self._time_origin, steps)

    def end_tick(self):
        """Take the simulator steps of this tick's body motion that the arms' motion or the settling did not:
        the number of steps taken (0 without a moving body)."""
        if not self.body_moves:
            return 0
        steps = self.env.world.kinematic_body.pending_steps
        self.env.world.advance(steps)
        return steps

    def body_pose(self):
        """The moving body's displacement from its rest pose (4x4), None when it does not move."""
        return self.env.world.kinematic_body.displacement() if self.body_moves else None

    def max_strain(self):
        return float(self.env.world.max_strain())

    def follow(self, targets_sim):
        """Straight-line kinematic move of both grippers to ``targets_sim`` (2, 3): (sim steps, flagged,
        max_strain). ``flagged``: the cloth passed the scene's strain limit (the env's ``blowup`` flag, which
        covers over-stretching as well as a real explosion; FakeRobot tells them apart)."""
        result = self.env.world.move_grippers(targets_sim, settle=False)
        return result.sim_steps, bool(result.blowup), float(result.max_strain)

    def settle(self, max_steps):
        """At most ``max_steps`` steps of settling: (steps done, settled)."""
        return self.env.world.settle(max_steps=max_steps)

    def render(self, rng, before_garment=False, camera_spec=None):
        """The scene's camera frame (or ``camera_spec``'s), its depth noise and dropout drawn from ``rng``;
        ``before_garment``: of the body alone."""
        return self.env.render(rng, before_garment=before_garment, camera_spec=camera_spec)

    @property
    def extra_cameras(self):
        """The scene's cameras beside the body (CameraSpecs), which the fake robot renders too."""
        return tuple(self.env.scene.extra_cameras)


def open_scene(name_or_path, motion=None, motion_speed=0.0, motion_start_s=-1.0):
    """(InsertionEnv, Scene, task monitor factory) for a scene name (config/scenes/) or YAML path.
    ``motion``: the body's motion on robot time (MotionSpec, dict or profile name; None or 'scene': the
    scene's ``motion:``); ``motion_speed`` > 0 replaces its speed (m/s or rad/s; 0: the profile's or scene's own),
    ``motion_start_s`` >= 0 its start (s of robot time after a reset)."""
    from garment_insertion_ros.sim.body_motion import MotionSpec
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.scene import load_scene
    scene = load_scene(name_or_path)
    spec = scene.motion if motion is None or motion == 'scene' else (
        motion if isinstance(motion, MotionSpec) else MotionSpec.from_dict(motion))
    if motion_speed and float(motion_speed) > 0:
        spec = spec.with_overrides(speed=float(motion_speed))
    if motion_start_s is not None and float(motion_start_s) >= 0:
        spec = spec.with_overrides(start_s=float(motion_start_s))
    env = InsertionEnv(scene, motion=spec, body_clock='external')
    return env, scene, task_monitor_for(scene)


def task_monitor_for(scene):
    """The fake robot's task monitor factory for ``scene``: the task's progress on the env's body."""
    def task_monitor(current_env):
        task = scene.task
        return TaskMonitor(task.axis_origin, task.axis_direction, task.target_depth, scene.scale,
                           current_env.body_points())
    return task_monitor
