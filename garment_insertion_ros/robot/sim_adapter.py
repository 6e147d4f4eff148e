"""The fake robot's only contact with the cloth simulator's API: opening a scene and stepping the cloth.

The fake robot needs finer control than ``InsertionEnv.move_grippers`` (a whole move, then an unbounded
settle): it moves the grippers a control period's worth at a time and settles in bounded chunks, through
the env's ClothWorld (``env.world``: ``move_grippers(targets, settle=False)`` and ``settle(max_steps)``).
"""
from garment_insertion_ros.robot.task_status import TaskMonitor


class ClothDriver:
    """Follow (move the grippers without settling) and settle a bounded number of steps."""

    def __init__(self, env):
        self.env = env

    def follow(self, targets_sim):
        """Straight-line kinematic move of both grippers to ``targets_sim`` (2, 3): (sim steps, flagged,
        max_strain). ``flagged``: the cloth passed the scene's strain limit (the env's ``blowup`` flag, which
        covers over-stretching as well as a real explosion; FakeRobot tells them apart)."""
        result = self.env.world.move_grippers(targets_sim, settle=False)
        return result.sim_steps, bool(result.blowup), float(result.max_strain)

    def settle(self, max_steps):
        """At most ``max_steps`` steps of settling: (steps done, settled)."""
        return self.env.world.settle(max_steps=max_steps)

    def render(self, rng):
        """The scene's camera frame, its depth noise and dropout drawn from ``rng``."""
        return self.env.render(rng)


def open_scene(name_or_path):
    """(InsertionEnv, Scene, task monitor factory) for a scene name (config/scenes/) or YAML path."""
    from garment_insertion_ros.sim.env import InsertionEnv
    from garment_insertion_ros.sim.scene import load_scene
    scene = load_scene(name_or_path)
    env = InsertionEnv(scene)

    def task_monitor(current_env):
        task = scene.task
        return TaskMonitor(task.axis_origin, task.axis_direction, task.target_depth, scene.scale,
                           current_env.body_points())
    return env, scene, task_monitor
