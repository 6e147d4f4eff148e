"""The fake robot's core (no ROS): Baxter-like arms whose tool points drag the cloth simulator's grippers.

Two worlds, kept apart on purpose: the cloth scene (sim.env.InsertionEnv, normalised units) and the arms
(robot.kinematics, their own PyBullet DIRECT client, metres in the base frame). The arms never collide with
the garment or the body; after every control period the simulator's grippers are moved to the arms' tool
points (mapped into the simulator by a SceneFrame). The left arm drives the simulated gripper that starts
on the robot's left (+y).

Time: ``tick()`` advances the robot by one control period along its trajectory and moves the cloth grippers
along; when a motion ends, the cloth is settled in bounded chunks over the following ticks, so no call
does unbounded work. Targets are planned at once (``command``): accepted ones replace the current motion,
refused ones leave the robot where it is and say why.

``phase`` is 'moving' (along a trajectory), 'settling' (the cloth settles after a motion) or 'idle' (nothing
changes until the next command: the robot and the cloth are at rest).

Joint trajectories (``follow_arm_trajectory``), as each arm's ros2_control joint_trajectory_controller takes
them, are the other way in (the arm bridge's): each replaces its arm's motion, checked against the joint
limits and slowed to the velocity limits; the Cartesian commands and their checks are robot/command_planning.py's.

``halt(reason)`` stops a motion where the arms are now (robot/stop.py says when): the arms hold, the cloth
settles from there, and ``halted`` stays true, with the reason, until the next accepted command or reset.
The simulated arms stop at once; a real arm's controller brings them to rest within its own limits.

A move that passes the scene's strain limit is reported like the closed-loop evaluation does
(control/episode.py): ``failure`` 'blowup' only for a real explosion (non-finite, or strain >=
control.episode.EXPLOSION_STRAIN), else 'caught_on_body' (the opening touches the body) or 'overstretched'.
"""
import time
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.control.motion import inverse_rigid, transform_points
from garment_insertion_ros.robot.command_planning import CommandPlanner, MotionConfig, Outcome
from garment_insertion_ros.robot.joint_commands import ArmsTrajectory, arm_trajectory
from garment_insertion_ros.robot.kinematics import BimanualKinematics
from garment_insertion_ros.robot.sim_adapter import ClothDriver
from garment_insertion_ros.robot.task_status import strain_failure
from garment_insertion_ros.robot.trajectory import JointTrajectory
from garment_insertion_ros.robot.urdf_builder import ARMS, joint_names as arm_joint_names


@dataclass
class FakeRobotConfig(MotionConfig):
    """The planning limits the bridge shares (MotionConfig) and the simulation's own."""
    control_period_s: float = 0.02
    settle_chunk_steps: int = 20         # cloth settling work per tick once a motion has ended
    settle_max_steps: int = 1500         # settling gives up after this many steps (the sim's own cap)


@dataclass
class TickReport:
    moving: bool
    sim_steps: int = 0
    blowup: bool = False
    seconds: float = 0.0
    failure: str = None


class FakeRobot:
    def __init__(self, env, scene_frame, config=None, kinematics=None, task_monitor_factory=None, cloth=None):
        self.env = env
        self.cloth = cloth or ClothDriver(env)
        self.frame = scene_frame
        self.config = config or FakeRobotConfig()
        self.kinematics = kinematics or BimanualKinematics(
            position_tolerance_m=self.config.ik_position_tolerance_m,
            orientation_tolerance_rad=self.config.ik_orientation_tolerance_rad)
        self.command_planner = CommandPlanner.from_config(self.kinematics, self.config)  # shared with the arm bridge
        self.planner = self.command_planner.motion_planner
        self._task_monitor_factory = task_monitor_factory
        self.task_monitor = None
        self.ready = False               # False until a reset put the arms on the simulated grippers
        self.not_ready_reason = 'not reset yet'
        self.gripper_of_arm = {'left': 0, 'right': 1}
        self.trajectory = JointTrajectory.hold(self.kinematics.joints, self.kinematics.limits.velocity)
        self.trajectory_time = 0.0
        self.robot_time = 0.0
        self.commands_accepted = 0
        self.commands_refused = 0
        self.arm_trajectories_accepted = 0
        self.arm_trajectories_refused = 0
        self.last_refusal = ''
        self.sim_steps = 0
        self._clear_failure()
        self.settling = False
        self._settle_steps = 0
        self.halted, self.halt_reason, self.halts = False, '', 0
        self.seed = None
        self._episodes = 0               # resets so far: part of the key of the last rendered frame
        self._last_frame = None          # (key, CameraFrame)
        self._extra_frames = {}          # extra camera index -> (key, CameraFrame)
        # False: the camera shows the body alone, as before the robot brings the garment in
        # (fake_robot_node garment_after_body_capture)
        self.garment_in_view = True

    # ---- episode -----------------------------------------------------------------------------------
    def reset(self, seed):
        """Rebuild the scene at ``seed`` and put the arms' tool points on the simulated grippers.

        Fails (robot not ready, every command refused) when a start grip is out of the arms' reach:
        the scene origin parameter must then put the scene in front of the robot.
        """
        self.seed = int(seed)
        self._episodes += 1          # a new scene: no frame of the previous one is reused
        self.env.reset(seed=self.seed)
        self.settling, self.sim_steps = False, 0
        self.halted, self.halt_reason = False, ''
        self._clear_failure()
        self.commands_accepted = self.commands_refused = 0
        self.arm_trajectories_accepted = self.arm_trajectories_refused = 0
        self.last_refusal = ''
        grippers = self.frame.points_to_base(self.env.gripper_positions())
        left_index = int(np.argmax(grippers[:, 1]))  # REP 103: +y is the robot's left
        self.gripper_of_arm = {'left': left_index, 'right': 1 - left_index}
        joints = self.kinematics.nominal_joints()
        for arm in ARMS:
            result = self.kinematics.solve(arm, grippers[self.gripper_of_arm[arm]], seed=self.kinematics.nominal_joints())
            if not result.reachable:
                self.ready = False
                self.not_ready_reason = (f'start grip out of reach, check scene_origin: {result.reason}')
                self._hold(joints)
                return Outcome(False, self.not_ready_reason)
            joints[self.kinematics.arm_slice(arm)] = result.joints
        self._hold(joints)
        self.ready = True
        self.not_ready_reason = ''
        self.task_monitor = self._task_monitor_factory(self.env) if self._task_monitor_factory else None
        return Outcome(True, details={'seed': self.seed, 'gripper_of_arm': dict(self.gripper_of_arm)})

    def _hold(self, joints):
        self.kinematics.set_joints(joints)
        self.trajectory = JointTrajectory.hold(joints, self.kinematics.limits.velocity)
        self.trajectory_time = 0.0

    # ---- commands ----------------------------------------------------------------------------------
    def command(self, positions, orientations=None):
        """Move the tool points to ``positions`` [left, right] (metres, base frame).

        An entry None keeps that arm's current goal (the end of its current motion): a per-arm command.
        ``orientations`` [left, right] (x, y, z, w) are used only with ``track_orientation``. Returns an
        Outcome; a refused command leaves the current motion untouched.
        """
        outcome = self._plan(positions, orientations)
        if outcome.accepted:
            self.commands_accepted += 1
        else:
            self.commands_refused += 1
            self.last_refusal = outcome.reason
        return outcome

    def halt(self, reason):
        """Stop where the arms are now (never refused). Returns True if a motion was cut short."""
        was_moving = self.moving
        self._hold(self.joints)
        self.settling = self.settling or was_moving   # the cloth comes to rest from where the arms stopped
        if not self.halted or was_moving:
            self.halts += 1
            self.halt_reason = str(reason)
        self.halted = True
        return was_moving

    def refuse(self, reason):
        """Count a target refused before it got here (e.g. a message in the wrong frame)."""
        self.commands_refused += 1
        self.last_refusal = reason
        return Outcome(False, reason)

    def refuse_arm_trajectory(self, reason):
        """Count a joint trajectory refused before it got here (e-stop, halt)."""
        self.arm_trajectories_refused += 1
        self.last_refusal = reason
        return Outcome(False, reason)

    def _plan(self, positions, orientations):
        if not self.ready:
            return Outcome(False, f'robot not ready: {self.not_ready_reason}')
        planned = self.command_planner.plan(self.joints, self.trajectory.final, positions, orientations)
        if planned.outcome.accepted:
            self.trajectory = planned.trajectory
            self.trajectory_time = 0.0
            self.settling = False
            self.halted, self.halt_reason = False, ''
        return planned.outcome

    def follow_arm_trajectory(self, arm, command):
        """Run ``command`` (robot.joint_commands.ArmCommand) on ``arm`` as its joint_trajectory_controller
        would: it replaces that arm's motion from now on, the other arm carries on with its own. No points:
        stop the arm and hold it where it is (never refused). Points outside the joint limits, of the wrong
        size or with NaN are refused as a whole (nothing changes); points faster than ``speed_scale`` x the
        joint velocity limits are slowed down to them (the reason says so). Returns an Outcome."""
        part = self.kinematics.arm_slice(arm)
        limits = self.kinematics.limits
        current = self.joints[part]
        if command.is_stop:
            trajectory, reason, details = JointTrajectory.hold(current, limits.velocity[part]), '', {}
        elif not self.ready:
            trajectory, reason, details = None, f'robot not ready: {self.not_ready_reason}', {}
        else:
            trajectory, reason, details = arm_trajectory(
                command, arm, arm_joint_names(arm), current, limits.lower[part], limits.upper[part],
                limits.velocity[part] * self.config.speed_scale)
        if trajectory is None:
            self.arm_trajectories_refused += 1
            self.last_refusal = reason
            return Outcome(False, reason)
        was_moving = self.moving
        self.trajectory = ArmsTrajectory.replacing(self.trajectory, self.trajectory_time,
                                                   np.arange(14)[part], trajectory)
        self.trajectory_time = 0.0
        if command.is_stop:
            self.settling = self.settling or was_moving  # the cloth comes to rest from where the arm stopped
        else:
            self.settling = False
            self.halted, self.halt_reason = False, ''
        self.arm_trajectories_accepted += 1
        return Outcome(True, reason, details)

    # ---- time --------------------------------------------------------------------------------------
    def tick(self):
        """Advance one control period: arms along the trajectory, cloth grippers after them, or settle."""
        started = time.perf_counter()
        period = self.config.control_period_s
        self.robot_time += period
        body_before = None
        if self.ready:
            self.cloth.begin_tick(self.robot_time, period)   # a moving body follows robot time
            body_before = self.cloth.body_pose()
        moving = self.ready and not self.trajectory.finished(self.trajectory_time)
        steps = 0
        if moving:
            self.trajectory_time = min(self.trajectory_time + period, self.trajectory.duration)
            self.kinematics.set_joints(self.trajectory.position(self.trajectory_time))
            steps, flagged, strain = self.cloth.follow(self._gripper_targets_sim())
            if flagged:
                self._strain_limit_passed(strain)
            self.settling = self.trajectory.finished(self.trajectory_time)
            self._settle_steps = 0
        elif self.settling:
            chunk = min(self.config.settle_chunk_steps, self.config.settle_max_steps - self._settle_steps)
            steps, settled = self.cloth.settle(chunk)
            self._settle_steps += steps
            self.settling = not settled and steps > 0 and self._settle_steps < self.config.settle_max_steps
        if self.ready:
            steps += self.cloth.end_tick()   # the cloth is stepped while the body moves, arms at rest or not
            if body_before is not None and not np.array_equal(body_before, self.cloth.body_pose()):
                self._body_moved_at_strain(self.cloth.max_strain())
        self.sim_steps += steps
        return TickReport(moving=moving, sim_steps=steps, blowup=self.blowup,
                          seconds=time.perf_counter() - started, failure=self.failure)

    # ---- strain-limit failures ---------------------------------------------------------------------
    def _clear_failure(self):
        self.failure = self.failure_detail = self.failure_strain = None
        self.max_strain_while_body_moved = None

    def _body_moved_at_strain(self, strain):
        """What the person felt: the garment's largest strain over the ticks in which the body moved (the
        offline evaluation's ``max_strain_while_body_moved``); reported, not a failure, as offline."""
        if np.isfinite(strain):
            previous = self.max_strain_while_body_moved
            self.max_strain_while_body_moved = strain if previous is None else max(previous, strain)

    def _strain_limit_passed(self, strain):
        """The cloth passed the scene's strain limit during a move: keep the episode's first failure,
        except that a later real blow-up replaces an over-stretch."""
        if self.failure == 'blowup':
            return
        opening = self._opening_in_body_frame()
        rule = self.task_monitor.rule if self.task_monitor is not None else None
        failure, detail = strain_failure(strain, opening, rule)
        if self.failure is None or failure == 'blowup':
            self.failure, self.failure_detail = failure, detail
            self.failure_strain = float(strain) if np.isfinite(strain) else None  # JSON has no NaN/inf

    @property
    def blowup(self):
        """True once the simulator really exploded this episode (not for an over-stretched cloth)."""
        return self.failure == 'blowup'

    def _gripper_targets_sim(self):
        tools = self.tool_positions()
        targets = np.empty((2, 3))
        for index, arm in enumerate(ARMS):
            targets[self.gripper_of_arm[arm]] = tools[index]
        return self.frame.points_to_sim(targets)

    # ---- state -------------------------------------------------------------------------------------
    @property
    def joints(self):
        return self.kinematics.joints

    @property
    def joint_names(self):
        return list(self.kinematics.joint_names)

    def joint_velocities(self):
        return self.trajectory.velocity(self.trajectory_time)

    @property
    def moving(self):
        return not self.trajectory.finished(self.trajectory_time)

    @property
    def phase(self):
        """'moving', 'settling' or 'idle' (at rest until the next command)."""
        if self.moving:
            return 'moving'
        return 'settling' if self.settling else 'idle'

    def tool_poses(self):
        """[(position (3,), quaternion (4,)) left, right] in metres in the base frame."""
        return self.kinematics.tool_poses()

    def tool_positions(self):
        return np.array([pose[0] for pose in self.tool_poses()])

    def render(self):
        """The camera frame. Its depth noise is drawn from a generator seeded by the episode seed and the
        simulator state (commands accepted, cloth steps so far), not by how many frames came before: while
        the robot and the cloth are at rest every frame is the same, so what the planner observes after a
        motion does not depend on when it looks."""
        key = self._frame_key()
        if self._last_frame is None or self._last_frame[0] != key:
            # Rendering is most of the fake camera's CPU time; at rest the frame is the same anyway, so it
            # is rendered once and not again until the state changes (the planner's cores stay free).
            rng = np.random.default_rng(list(key[1:4]))
            frame = self.cloth.render(rng, before_garment=not self.garment_in_view)
            for image in (frame.rgb, frame.depth, frame.segmentation):
                image.setflags(write=False)   # shared by every caller until the next render
            self._last_frame = (key, frame)
        return self._last_frame[1]

    def _frame_key(self):
        """What a camera frame depends on: the episode, its seed and the simulator's state."""
        return (self._episodes, int(self.seed or 0), int(self.commands_accepted), int(self.sim_steps),
                self.garment_in_view)

    @property
    def extra_cameras(self):
        """The scene's cameras beside the body (CameraSpecs; none for most scenes)."""
        return tuple(getattr(self.cloth, 'extra_cameras', ()))

    def render_extra_cameras(self, indices=None):
        """The frames of the scene's extra cameras (beside the body; ``indices`` into ``extra_cameras``,
        default all), each rendered like ``render``'s: once per simulator state, its noise seeded by it and
        the camera's index."""
        specs = self.extra_cameras
        indices = range(len(specs)) if indices is None else indices
        key = self._frame_key()
        frames = []
        for index in indices:
            cached = self._extra_frames.get(index)
            if cached is None or cached[0] != key:
                rng = np.random.default_rng(list(key[1:4]) + [index + 1])
                frame = self.cloth.render(rng, before_garment=not self.garment_in_view, camera_spec=specs[index])
                for image in (frame.rgb, frame.depth, frame.segmentation):
                    image.setflags(write=False)
                cached = self._extra_frames[index] = (key, frame)
            frames.append(cached[1])
        return frames

    def _opening_in_body_frame(self):
        """The opening where the body's rest pose is (the task and the success rule are defined there)."""
        opening = self.env.opening_points()
        displacement = self.env.body_displacement() if hasattr(self.env, 'body_displacement') else None
        if displacement is None or np.array_equal(displacement, np.eye(4)):
            return opening
        return transform_points(inverse_rigid(displacement), opening)

    def opening_points_base(self):
        return self.frame.points_to_base(self.env.opening_points())

    def body_points_base(self):
        return self.frame.points_to_base(self.env.body_points())

    def task_status(self):
        """JSON-ready episode status. ``step`` counts the commands executed (accepted) since the reset.
        ``failure`` (None, 'blowup', 'caught_on_body' or 'overstretched') stays for the rest of the episode
        once a move passed the scene's strain limit, with ``failure_detail`` and ``failure_strain``;
        ``blowup`` is true only for a real simulator explosion. ``max_strain_while_body_moved``: None while the
        body has not moved in this episode."""
        status = {'seed': self.seed, 'step': self.commands_accepted, 'ready': self.ready, 'moving': self.moving,
                  'settling': self.settling, 'phase': self.phase, 'halted': self.halted,
                  'halt_reason': self.halt_reason, 'halts': self.halts,
                  'commands_accepted': self.commands_accepted, 'commands_refused': self.commands_refused,
                  'arm_trajectories_accepted': self.arm_trajectories_accepted,
                  'arm_trajectories_refused': self.arm_trajectories_refused, 'last_refusal': self.last_refusal,
                  'sim_steps': self.sim_steps, 'robot_time_s': round(self.robot_time, 3), 'blowup': self.blowup,
                  'failure': self.failure, 'failure_detail': self.failure_detail,
                  'failure_strain': self.failure_strain,
                  'max_strain_while_body_moved': self.max_strain_while_body_moved}
        if not self.ready:
            status['error'] = self.not_ready_reason
        if self.task_monitor is not None:
            status.update(self.task_monitor.assess(self._opening_in_body_frame()))
        return status

    def close(self):
        self.kinematics.close()
        self.env.close()
