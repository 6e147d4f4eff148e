"""The bridge to a real arm (no ROS): tool targets in, one joint trajectory per arm controller out.

What the fake robot does with a target, the bridge does for a robot driven through ros2_control's
joint_trajectory_controller: the same planning and refusals (robot/command_planning.py, on the same URDF's
kinematics, from the arms' measured joints), the same stop rules (robot/stop.py), and the motion status the
planner's lock-step reads, judged from the bridge's own trajectory timing and the measured joints:

- a target is refused while the e-stop is asserted, when it is stamped too long ago (or not at all), when the
  measured joints are missing or older than ``joint_state_timeout_s``, or for any reason the planning gives;
  an accepted one becomes an ``ArmCommand`` per arm (positions, velocities, time_from_start), both arms
  timed alike so they move as one;
- e-stop, halt and the dead-man drop the bridge's trajectory and send each controller a stop at once, never
  checked, and again every ``stop_time_s`` until the measured joints are at rest (a stop repeated sooner would
  start the controller's approach to the hold point over again): by default one point at the joints measured
  when the stop came, reached in ``stop_time_s`` (``stop_message`` 'hold_point': ros2_controllers' controller
  since Humble refuses an empty trajectory), or an empty trajectory ('empty': the ROS 1 and industrial-driver
  convention for "stop and hold"); an empty one too whenever no fresh measurement is there to hold;
- phase: 'moving' while the bridge's trajectory runs by its own timing, while the measured joints move, while
  they cannot be judged (joint states missing or stale), and while they are farther than ``goal_tolerance_rad``
  from the trajectory's end, for up to ``goal_time_s`` after it (an arm that started late has not done the
  motion yet, however still it is); then 'settling' for ``settle_time_s`` (the garment comes to rest after the
  arms) and 'idle' (``settled``). ``goal_reached`` says whether the measured joints got there.

Commands go out through ``send({arm: ArmCommand})``, called under the bridge's lock: no stop can come between
accepting a target and sending its trajectories, nor a repeated stop after a newer accepted target. Every
method may be called from any thread (``command`` and ``tool_poses`` from one thread each); the planning (IK)
runs outside the lock, so a stop never waits for it, and a target whose planning a stop overtook is refused.
Times are ``clock_ns`` (the ROS node's clock).
"""
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.robot.command_planning import CommandPlanner, MotionConfig, Outcome
from garment_insertion_ros.robot.joint_commands import ArmCommand, arm_points
from garment_insertion_ros.robot.kinematics import BimanualKinematics
from garment_insertion_ros.robot.stop import ESTOP_REFUSAL, StopConfig, deadman_reason, target_age_refusal
from garment_insertion_ros.robot.urdf_builder import ARMS

STOP_MESSAGES = ('hold_point', 'empty')


@dataclass
class ArmBridgeConfig:
    motion: MotionConfig = field(default_factory=MotionConfig)
    stop: StopConfig = field(default_factory=StopConfig)
    joint_state_timeout_s: float = 0.5
    at_rest_velocity_rad_s: float = 0.01
    settle_time_s: float = 0.3
    stop_message: str = 'hold_point'
    stop_time_s: float = 0.1
    goal_tolerance_rad: float = 0.01
    goal_time_s: float = 1.0

    def __post_init__(self):
        if self.stop_message not in STOP_MESSAGES:
            raise ValueError(f'stop_message must be one of {STOP_MESSAGES}, got {self.stop_message!r}')
        for name in ('joint_state_timeout_s', 'at_rest_velocity_rad_s', 'stop_time_s', 'goal_tolerance_rad'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')
        for name in ('settle_time_s', 'goal_time_s'):
            if not getattr(self, name) >= 0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)}')


class MeasuredJoints:
    """The newest measured position (and velocity) of every joint, as joint_states report them, which may
    come in pieces (one message per arm). A velocity not reported is taken from the last two positions."""

    def __init__(self, names):
        self.names = list(names)
        self._index = {name: i for i, name in enumerate(self.names)}
        size = len(self.names)
        self.positions = np.full(size, np.nan)
        self.velocities = np.full(size, np.nan)
        self.received_ns = np.zeros(size, dtype=np.int64)   # 0: never
        self.stamp_ns = 0                                   # header stamp of the newest message

    def update(self, names, positions, velocities, stamp_ns, now_ns):
        if len(positions) != len(names):
            return f'joint_states has {len(names)} names but {len(positions)} positions'
        reported = len(velocities) == len(names)
        for k, name in enumerate(names):
            i = self._index.get(name)
            if i is None:
                continue   # a joint of something else (a gripper, a head)
            position = float(positions[k])
            if reported:
                velocity = float(velocities[k])
            elif self.received_ns[i] and now_ns > self.received_ns[i]:
                velocity = (position - self.positions[i]) / ((now_ns - self.received_ns[i]) * 1e-9)
            else:
                velocity = np.nan
            self.positions[i], self.velocities[i], self.received_ns[i] = position, velocity, now_ns
        self.stamp_ns = int(stamp_ns) if stamp_ns else int(now_ns)
        return None

    def problem(self, now_ns, timeout_s):
        """Why the measurement cannot be used now (missing, stale, NaN), or None."""
        missing = [n for n, t in zip(self.names, self.received_ns) if t == 0]
        if missing:
            return f'no joint_states received for {", ".join(missing[:3])}{" ..." if len(missing) > 3 else ""}'
        age_s = (now_ns - int(self.received_ns.min())) * 1e-9
        if age_s > timeout_s:
            return f'joint_states are {age_s:.2f} s old (joint_state_timeout_s {timeout_s:g} s)'
        if not np.all(np.isfinite(self.positions)):
            return 'joint_states hold NaN or inf positions'
        return None

    def at_rest(self, now_ns, timeout_s, velocity_rad_s):
        if self.problem(now_ns, timeout_s) is not None:
            return False
        speeds = np.abs(self.velocities)
        return bool(np.all(np.isfinite(speeds)) and speeds.max() <= velocity_rad_s)


class ArmBridge:
    def __init__(self, send, config=None, clock_ns=time.time_ns, kinematics=None):
        self._send = send
        self.config = config or ArmBridgeConfig()
        motion = self.config.motion
        self.kinematics = kinematics or BimanualKinematics(
            position_tolerance_m=motion.ik_position_tolerance_m,
            orientation_tolerance_rad=motion.ik_orientation_tolerance_rad)
        self._fk = BimanualKinematics()   # the measured tool poses, from another thread than the planning
        self.planner = CommandPlanner.from_config(self.kinematics, motion)
        self.joint_names = list(self.kinematics.joint_names)
        self.arm_joint_names = {arm: tuple(self.joint_names[self.kinematics.arm_slice(arm)]) for arm in ARMS}
        self._clock_ns = clock_ns
        self._lock = threading.Lock()
        self.measured = MeasuredJoints(self.joint_names)
        self.trajectory, self.trajectory_start_ns = None, None
        self.commands_accepted = self.commands_refused = 0
        self.last_refusal, self.last_command_stamp_ns = '', None
        self.estop = self.halted = self.stopping = False
        self.halt_reason, self.halts = '', 0
        self._stop_epoch = 0        # bumped by every halt: a plan that a halt overtook is refused
        self._hold = None           # (14,) the measured joints the arms stop at
        self._stop_sent_ns = None
        self._last_alive_ns = None
        self._rest_since_ns = None
        self._phase = 'moving'
        self._goal_reached = None   # None: no trajectory of ours to reach (none yet, or stopped)
        self._motion_key = None

    # ---- measurements ------------------------------------------------------------------------------
    def joint_state(self, names, positions, velocities=(), stamp_ns=0):
        """One joint_states message. Returns a reason when it cannot be read (it is then ignored), else None."""
        with self._lock:
            return self.measured.update(list(names), list(positions), list(velocities), stamp_ns, self._clock_ns())

    def tool_poses(self):
        """[(position, quaternion xyzw) left, right] by FK of the measured joints, and the stamp of the
        joint_states they come from; None while some joint was never measured. One thread at a time."""
        with self._lock:
            joints, stamp_ns = self.measured.positions.copy(), self.measured.stamp_ns
        if not np.all(np.isfinite(joints)):
            return None
        return self._fk.tool_poses(joints), stamp_ns

    # ---- targets -----------------------------------------------------------------------------------
    def command(self, positions, orientations=None, stamp_ns=None):
        """Plan the tool target ``positions`` [left, right] (metres, base frame; None keeps that arm's goal),
        stamped ``stamp_ns``; an accepted one is sent. Returns the Outcome."""
        with self._lock:
            now_ns = self._clock_ns()
            self._last_alive_ns = now_ns
            refusal = ESTOP_REFUSAL if self.estop else \
                target_age_refusal(stamp_ns, now_ns, self.config.stop.max_target_age_s)
            if refusal is None:
                problem = self.measured.problem(now_ns, self.config.joint_state_timeout_s)
                refusal = None if problem is None else f'robot not ready: {problem}'
            if refusal is not None:
                return self._refused(Outcome(False, refusal))
            current = self.measured.positions.copy()
            goal = self.trajectory.final if self.trajectory is not None else current
            epoch = self._stop_epoch
        planned = self.planner.plan(current, goal, positions, orientations)
        if not planned.outcome.accepted:
            with self._lock:
                return self._refused(planned.outcome)
        commands = {}
        for arm in ARMS:
            times, points, velocities = arm_points(planned.trajectory, self.kinematics.arm_slice(arm))
            commands[arm] = ArmCommand(self.arm_joint_names[arm], tuple(times), tuple(map(tuple, points)),
                                       tuple(map(tuple, velocities)))
        with self._lock:
            if self.estop or self._stop_epoch != epoch:
                return self._refused(Outcome(False, f'dropped by a halt ({self.halt_reason})'))
            self._send(commands)
            self.trajectory, self.trajectory_start_ns = planned.trajectory, self._clock_ns()
            self.commands_accepted += 1
            self.last_command_stamp_ns = stamp_ns
            self.halted, self.halt_reason, self.stopping = False, '', False
        return planned.outcome

    def refuse(self, reason):
        """Count a target refused before it got here (a message in the wrong frame or of the wrong length)."""
        with self._lock:
            return self._refused(Outcome(False, reason))

    def _refused(self, outcome):
        self.commands_refused += 1
        self.last_refusal = outcome.reason
        return outcome

    # ---- stops -------------------------------------------------------------------------------------
    def set_estop(self, asserted, reason='e-stop asserted'):
        """Assert (halt now, refuse every target) or release (nothing resumes)."""
        with self._lock:
            self.estop = bool(asserted)
            if asserted:
                self._halt(reason)

    def halt(self, reason):
        """Stop where the arms are now: the stop goes out at once (never refused)."""
        with self._lock:
            self._halt(reason)

    def heartbeat(self):
        with self._lock:
            self._last_alive_ns = self._clock_ns()

    def _halt(self, reason):
        now_ns = self._clock_ns()
        was_moving = self._update_phase(now_ns) == 'moving'
        new_stop = not self.stopping   # a stop repeated by the planner changes neither the point nor the schedule
        if new_stop:
            self._hold = self._hold_joints(now_ns)
        self.trajectory, self.trajectory_start_ns = None, None
        self.stopping = True
        self._stop_epoch += 1
        if not self.halted or was_moving:
            self.halts += int(new_stop)   # counted once per stop, however often it is asked for
            self.halt_reason = str(reason)
        self.halted = True
        if new_stop:
            self._send_stop(now_ns)

    def _hold_joints(self, now_ns):
        """Where a stop holds the arms: the joints measured now. Without a fresh measurement, where the
        bridge's running trajectory has the controllers now (their setpoint: no jump), else the joints last
        measured. None when nothing was ever measured (then no trajectory of ours can be running): only the
        empty stop is left, which ros2_controllers' joint_trajectory_controller refuses since Humble."""
        if self.measured.problem(now_ns, self.config.joint_state_timeout_s) is None:
            return self.measured.positions.copy()
        if self.trajectory is not None:
            return self.trajectory.position((now_ns - self.trajectory_start_ns) * 1e-9)
        if np.all(np.isfinite(self.measured.positions)):
            return self.measured.positions.copy()
        return None

    def _send_stop(self, now_ns):
        self._send(self._stop_commands())
        self._stop_sent_ns = now_ns

    def _stop_commands(self):
        """{arm: ArmCommand} that stop each controller: the hold point, or an empty trajectory."""
        commands = {}
        for arm in ARMS:
            names = self.arm_joint_names[arm]
            if self.config.stop_message == 'hold_point' and self._hold is not None:
                part = self._hold[self.kinematics.arm_slice(arm)]
                commands[arm] = ArmCommand(names, (self.config.stop_time_s,), (tuple(part),), ((0.0,) * len(part),))
            else:
                commands[arm] = ArmCommand(names)
        return commands

    # ---- time --------------------------------------------------------------------------------------
    def tick(self):
        """Once per control period: the dead-man, the stop repeated until the arms are at rest, the phase.
        Returns the motion status when it changed, else None."""
        with self._lock:
            now_ns = self._clock_ns()
            if not self.stopping and self.trajectory is not None and self._last_alive_ns is not None:
                reason = deadman_reason(self._update_phase(now_ns) == 'moving', self._last_alive_ns * 1e-9,
                                        now_ns * 1e-9, self.config.stop.deadman_timeout_s)
                if reason is not None:
                    self._halt(reason)
            elif self.stopping:
                if self.measured.at_rest(now_ns, self.config.joint_state_timeout_s,
                                         self.config.at_rest_velocity_rad_s):
                    self.stopping = False
                elif (now_ns - self._stop_sent_ns) * 1e-9 >= self.config.stop_time_s:
                    self._send_stop(now_ns)
            self._update_phase(now_ns)
            return self._motion_status_if_changed(now_ns)

    def _update_phase(self, now_ns):
        running = short_of_goal = False
        self._goal_reached = None
        if self.trajectory is not None:
            elapsed_s = (now_ns - self.trajectory_start_ns) * 1e-9
            running = elapsed_s < self.trajectory.duration
            error = float(np.max(np.abs(self.measured.positions - self.trajectory.final)))
            self._goal_reached = bool(error <= self.config.goal_tolerance_rad)
            short_of_goal = not self._goal_reached and elapsed_s < self.trajectory.duration + self.config.goal_time_s
        if running or short_of_goal or not self.measured.at_rest(now_ns, self.config.joint_state_timeout_s,
                                                                 self.config.at_rest_velocity_rad_s):
            self._rest_since_ns, self._phase = None, 'moving'
        else:
            if self._rest_since_ns is None:
                self._rest_since_ns = now_ns
            settling = (now_ns - self._rest_since_ns) * 1e-9 < self.config.settle_time_s
            self._phase = 'settling' if settling else 'idle'
        return self._phase

    def _motion_status_if_changed(self, now_ns):
        problem = self.measured.problem(now_ns, self.config.joint_state_timeout_s)
        key = (self._phase, self.commands_accepted, self.last_command_stamp_ns, self.halted, self.halts,
               self.estop, problem is None)
        if key == self._motion_key:
            return None
        self._motion_key = key
        return {'phase': self._phase, 'settled': self._phase == 'idle', 'stamp_ns': int(now_ns),
                'commands_accepted': self.commands_accepted, 'last_command_stamp_ns': self.last_command_stamp_ns,
                'seed': None, 'halted': self.halted, 'halt_reason': self.halt_reason, 'halts': self.halts,
                'estop': self.estop, 'joint_states': problem or 'ok', 'goal_reached': self._goal_reached}

    def status(self):
        """JSON-ready counters for the node's own status topic."""
        with self._lock:
            now_ns = self._clock_ns()
            oldest = int(self.measured.received_ns.min())
            return {'phase': self._phase, 'commands_accepted': self.commands_accepted,
                    'commands_refused': self.commands_refused, 'last_refusal': self.last_refusal,
                    'halted': self.halted, 'halt_reason': self.halt_reason, 'halts': self.halts,
                    'estop': self.estop, 'stopping': self.stopping,
                    'joint_states': self.measured.problem(now_ns, self.config.joint_state_timeout_s) or 'ok',
                    'joint_state_age_s': round((now_ns - oldest) * 1e-9, 3) if oldest else None}

    def close(self):
        self.kinematics.close()
        self._fk.close()
