"""The closed-loop environment's interface (sim/env.InsertionEnv) with every move executed by the fake robot's
arms (grippers in the arms' order [left, right], as the ROS topics have them), as fake_robot_node executes a /bimanual_target: IK and a joint trajectory within the joint and velocity
limits, the cloth grippers following the tool points control period by control period, then the cloth
settling in chunks until the robot reports itself at rest. ``run_episode`` on it is the offline twin of the
ROS stack in lock-step, so an offline trial and the same trial through the nodes can be compared.
"""
import numpy as np

from garment_insertion_ros.robot.fake_robot import FakeRobot
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.sim_adapter import task_monitor_for
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.world import MoveResult


def robot_env_for(scene):
    """A RobotEnv over a new simulator of ``scene`` (a loaded Scene), its body moving on robot time as in
    fake_robot_node; ``close()`` it."""
    env = InsertionEnv(scene, body_clock='external')
    return RobotEnv(FakeRobot(env, scene_frame_for(scene), task_monitor_factory=task_monitor_for(scene)))


class RobotEnv:
    def __init__(self, robot, max_ticks_per_move=20000):
        self.robot = robot
        self.max_ticks_per_move = int(max_ticks_per_move)

    def close(self):
        self.robot.close()

    def wait(self, seconds):
        """Let ``seconds`` of robot time pass with the arms where they are (a moving body goes on moving)."""
        for _ in range(max(1, int(round(float(seconds) / self.robot.config.control_period_s)))):
            self.robot.tick()

    def __getattr__(self, name):   # the scene, clouds and body motion of the simulator underneath
        return getattr(self.robot.env, name)

    def reset(self, seed=0):
        outcome = self.robot.reset(seed)
        if not outcome.accepted:
            raise RuntimeError(f'the fake robot could not start the episode: {outcome.reason}')

    def gripper_positions(self):
        """The arms' tool points [left, right] (what the robot reports on /ee_poses, in that order), in the
        simulator's units. After a reset they sit within the IK tolerance of the simulator's grippers, after a
        move on them."""
        return self.robot.frame.points_to_sim(self.robot.tool_positions())

    def move_grippers(self, targets):
        """Move the tool points [left, right] (normalised) to ``targets`` through the arms; a target the robot
        refuses leaves everything where it is (``refused`` on the result)."""
        robot = self.robot
        positions = list(robot.frame.points_to_base(np.asarray(targets, float).reshape(2, 3)))
        failure_before = robot.failure
        steps_before = robot.sim_steps
        outcome = robot.command(positions)
        if outcome.accepted:
            for _ in range(self.max_ticks_per_move):
                robot.tick()
                if robot.phase == 'idle':
                    break
        world = robot.env.world
        flagged = robot.failure is not None and robot.failure != failure_before
        strain = robot.failure_strain if flagged and robot.failure_strain is not None else world.max_strain()
        result = MoveResult(blowup=flagged, sim_steps=robot.sim_steps - steps_before, settle_steps=0,
                            settled=robot.phase == 'idle', max_strain=float(strain), contacts=world.contact_count())
        result.refused = None if outcome.accepted else outcome.reason
        return result

    # A follow move is a target like any other for the robot: it executes it, then the cloth settles.
    follow_grippers = move_grippers
