"""Runs a FakeRobot in its own thread, paced to wall-clock time, so ROS callbacks never wait on physics.

The ROS side talks to the thread through a mailbox: the latest target (newer ones replace older ones not
yet planned), a reset request (the caller waits for it), and a running flag. The thread reports through
the listener's methods, called from the thread itself:

- ``on_state(state)`` after every control period (joints, tool poses, motion phase and the tag of the last
  accepted command: a listener can tell from it when the robot has executed a command and come to rest),
- ``on_camera(frame, opening_base, body_base)`` at the camera rate,
- ``on_status(status_dict)`` at the status rate,
- ``on_command(outcome, source, tag)`` for every target planned (accepted or refused; ``tag`` as given to
  ``submit_target``, None for a message that could not be read),
- ``on_error(text)`` when a step raised: the loop carries on.

Stops (robot/stop.py) come before everything else in the thread's loop: ``set_estop`` and ``request_halt``
halt the arms at the next pass of the loop, whatever else is waiting, and drop a target still waiting to be
planned; while the e-stop is asserted every target is refused. Joint trajectories per arm
(``submit_arm_trajectory``) go the same way, except that an empty one (a stop) always runs. ``alive()`` (a
heartbeat), every target and every joint trajectory feed the dead-man, which halts a motion when all fall
silent. A target whose stamp (``submit_target``'s ``stamp_ns``, on the ``clock_ns`` clock) is too old when
its turn comes is refused.

Time never runs faster than the wall clock; when a period's work takes longer, the robot falls behind
(slow motion) instead of skipping ahead, and ``real_time_factor`` in the status says by how much.
"""
import threading
import time
import traceback
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.robot.fake_robot import Outcome
from garment_insertion_ros.robot.stop import ESTOP_REFUSAL, StopConfig, deadman_reason, target_age_refusal


@dataclass(frozen=True)
class RobotState:
    joint_names: list
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    tool_poses: list          # [(position (3,), quaternion xyzw (4,)) left, right], metres, base frame
    moving: bool
    phase: str = 'idle'       # FakeRobot.phase: 'moving', 'settling' or 'idle' (at rest until the next command)
    commands_accepted: int = 0
    command_tag: object = None  # ``tag`` of the last accepted submit_target (None since the reset)
    halted: bool = False      # stopped by a halt, e-stop or the dead-man (until the next accepted command or reset)
    halt_reason: str = ''
    halts: int = 0            # halts that stopped a motion or began a halted state, since start-up
    estop: bool = False       # the e-stop is asserted: every target is refused


class _PendingTarget:
    def __init__(self, positions, orientations, source, tag=None, stamp_ns=None):
        self.positions, self.orientations, self.source, self.tag = positions, orientations, source, tag
        self.stamp_ns = stamp_ns


class RobotRunner:
    def __init__(self, robot, listener, camera_period_s=0.1, status_period_s=0.5, render=None, stop_config=None,
                 clock_ns=time.time_ns):
        """``clock_ns``: the clock target stamps are read on (the ROS node's clock in the node)."""
        self.robot = robot
        self.listener = listener
        self.control_period_s = robot.config.control_period_s
        self.camera_period_s = float(camera_period_s)
        self.status_period_s = float(status_period_s)
        self._render = render or robot.render
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._pending_target = None
        self._pending_arm_commands = {}      # arm -> (ArmCommand, source): the newest joint trajectory per arm
        self._input_refusals = []            # (reason, source) of messages refused by the ROS side
        self._pending_reset = None           # (seed, done Event, result holder)
        self._pending_halt = None            # reason of a halt not yet carried out
        self._estop = False
        self._last_alive_s = None            # monotonic time of the last target or heartbeat
        self._last_heartbeat_s = None
        self.stop_config = stop_config or StopConfig()
        self._clock_ns = clock_ns
        self._running = True
        self._thread = threading.Thread(target=self._loop, name='fake_robot_sim', daemon=True)
        self._tick_seconds = []              # recent tick durations, for the status
        self._stepping_ticks = []            # (seconds, sim steps) of recent ticks that stepped the cloth
        self._clock_window = []              # (wall time, robot time) of recent ticks
        self.command_tag = None              # tag of the last accepted target (simulation thread only)

    # ---- mailbox (any thread) ----------------------------------------------------------------------
    def start(self):
        self._thread.start()

    def stop(self, timeout=5.0):
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def submit_target(self, positions, orientations=None, source='bimanual_target', tag=None, stamp_ns=None):
        """Queue a target for the simulation thread; one still waiting there is dropped (and reported).
        ``tag`` (e.g. the message's stamp) is reported in RobotState.command_tag once the target is accepted.
        ``stamp_ns``: when the data it was planned from was taken (its age is checked before it starts)."""
        pending = _PendingTarget(positions, orientations, source, tag, stamp_ns)
        with self._lock:
            superseded, self._pending_target = self._pending_target, pending
            self._last_alive_s = time.monotonic()
        if superseded is not None:
            self.listener.on_command(Outcome(False, 'superseded by a newer target before it was planned'),
                                     superseded.source, superseded.tag)
        self._wake.set()

    def submit_arm_trajectory(self, arm, command, source):
        """Queue one arm controller's joint trajectory (robot.joint_commands.ArmCommand) for the simulation
        thread; one still waiting for the same arm is dropped (and reported). It feeds the dead-man as a target
        does; a halt drops it and the e-stop refuses it, except an empty one (a stop)."""
        with self._lock:
            superseded = self._pending_arm_commands.get(arm)
            self._pending_arm_commands[arm] = (command, source)
            self._last_alive_s = time.monotonic()
        if superseded is not None:
            self.listener.on_command(Outcome(False, 'superseded by a newer trajectory before it was run'),
                                     superseded[1], None)
        self._wake.set()

    def request_halt(self, reason):
        """Halt the arms where they are at the next pass of the simulation thread (any thread may call)."""
        with self._lock:
            self._pending_halt = str(reason)
        self._wake.set()

    def set_estop(self, asserted, reason='e-stop asserted'):
        """Assert (halt now, refuse every target) or release (accept new targets; nothing resumes)."""
        with self._lock:
            self._estop = bool(asserted)
            if asserted:
                self._pending_halt = str(reason)
        self._wake.set()

    @property
    def estop(self):
        with self._lock:
            return self._estop

    def alive(self):
        """A heartbeat from the commander: keeps a motion in progress going (the dead-man)."""
        with self._lock:
            self._last_alive_s = self._last_heartbeat_s = time.monotonic()

    def refuse_input(self, reason, source):
        """A target message that could not even be read (wrong frame, wrong length): counted and reported
        like any refusal, without touching the target waiting to be planned."""
        with self._lock:
            self._input_refusals.append((reason, source))
        self._wake.set()

    def request_reset(self, seed, timeout=60.0):
        """Reset in the simulation thread and wait for it; returns the reset Outcome."""
        done, result = threading.Event(), {}
        with self._lock:
            self._pending_reset = (int(seed), done, result)
            self._pending_target = None          # a target for the old episode must not run in the new one
        self._wake.set()
        if not done.wait(timeout):
            return Outcome(False, f'reset did not finish within {timeout:.0f} s')
        return result['outcome']

    def set_running(self, running):
        with self._lock:
            self._running = bool(running)
        self._wake.set()

    @property
    def running(self):
        with self._lock:
            return self._running

    # ---- the simulation thread ---------------------------------------------------------------------
    def _loop(self):
        next_tick = next_camera = next_status = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                halt, self._pending_halt = self._pending_halt, None
                reset, self._pending_reset = self._pending_reset, None
                target, self._pending_target = self._pending_target, None
                arm_commands, self._pending_arm_commands = self._pending_arm_commands, {}
                refusals, self._input_refusals = self._input_refusals, []
                running, estop, last_alive = self._running, self._estop, self._last_alive_s
            if halt is None:
                halt = deadman_reason(running and self.robot.moving, last_alive, time.monotonic(),
                                      self.stop_config.deadman_timeout_s)
            if halt is not None:  # first: no reset, target or tick may come between a stop and the arms
                self._guarded(self._do_halt, halt, target)
                target = None
            if reset is not None:
                self._do_reset(*reset)
                next_camera = next_status = time.monotonic()
            for reason, source in refusals:
                self.listener.on_command(self.robot.refuse(reason), source, None)
            if target is not None:
                self._guarded(self._do_command, target, estop)
            for arm, (command, source) in arm_commands.items():
                self._guarded(self._do_arm_trajectory, arm, command, source, estop, halt)
            now = time.monotonic()
            if now >= next_tick:  # a wake-up by a new target is served at once but never adds a tick
                if running:
                    self._guarded(self._do_tick)
                else:
                    self._clock_window.clear()   # a pause is not the physics falling behind
                self._guarded(self._publish_state)
                # Keep the schedule through small delays; after falling a whole period behind, drop the
                # backlog (slow motion) rather than running ticks back to back to catch up.
                next_tick += self.control_period_s
                if next_tick < time.monotonic() - self.control_period_s:
                    next_tick = time.monotonic()
            now = time.monotonic()
            if now >= next_camera:
                self._guarded(self._publish_camera)
                next_camera = max(next_camera + self.camera_period_s, now)
            if now >= next_status:
                self._guarded(self._publish_status)
                next_status = max(next_status + self.status_period_s, now)
            self._wake.wait(max(0.0, min(next_tick, next_camera, next_status) - time.monotonic()))
            self._wake.clear()

    def _guarded(self, action, *args):
        try:
            action(*args)
        except Exception as exc:  # noqa: BLE001 - the robot must keep running and say what went wrong
            self.listener.on_error(f'{action.__name__} failed: {exc!r}\n{traceback.format_exc(limit=4)}')

    def _do_reset(self, seed, done, result):
        self.command_tag = None
        try:
            result['outcome'] = self.robot.reset(seed)
        except Exception as exc:  # noqa: BLE001
            self.robot.ready = False
            self.robot.not_ready_reason = f'reset failed: {exc!r}'
            result['outcome'] = Outcome(False, self.robot.not_ready_reason)
        self._tick_seconds.clear()
        self._stepping_ticks.clear()
        self._clock_window.clear()
        done.set()

    def _do_halt(self, reason, dropped_target):
        self.robot.halt(reason)
        self._publish_state()   # the halted state goes out at once, not at the next tick
        if dropped_target is not None:
            self.listener.on_command(self.robot.refuse(f'dropped by a halt ({reason})'), dropped_target.source,
                                     dropped_target.tag)

    def _do_command(self, target, estop):
        refusal = ESTOP_REFUSAL if estop else \
            target_age_refusal(target.stamp_ns, self._clock_ns(), self.stop_config.max_target_age_s)
        if refusal is not None:
            self.listener.on_command(self.robot.refuse(refusal), target.source, target.tag)
            return
        outcome = self.robot.command(target.positions, target.orientations)
        if outcome.accepted:
            self.command_tag = target.tag
        self.listener.on_command(outcome, target.source, target.tag)

    def _do_arm_trajectory(self, arm, command, source, estop, halt):
        if command.is_stop or not (estop or halt):
            outcome = self.robot.follow_arm_trajectory(arm, command)
        else:
            outcome = self.robot.refuse_arm_trajectory(ESTOP_REFUSAL if estop else f'dropped by a halt ({halt})')
        self.listener.on_command(outcome, source, None)

    def _do_tick(self):
        report = self.robot.tick()
        self._tick_seconds = (self._tick_seconds + [report.seconds])[-200:]
        self._clock_window = (self._clock_window + [(time.monotonic(), self.robot.robot_time)])[-250:]
        if report.sim_steps:
            self._stepping_ticks = (self._stepping_ticks + [(report.seconds, report.sim_steps)])[-200:]

    def _publish_state(self):
        robot = self.robot
        velocities = robot.joint_velocities() if self.running else np.zeros(len(robot.joint_names))  # paused: still
        self.listener.on_state(RobotState(robot.joint_names, robot.joints, velocities, robot.tool_poses(),
                                          robot.moving, robot.phase, robot.commands_accepted, self.command_tag,
                                          robot.halted, robot.halt_reason, robot.halts, self.estop))

    def _publish_camera(self):
        if not self.robot.ready:
            return
        frame = self._render()
        self.listener.on_camera(frame, self.robot.opening_points_base(), self.robot.body_points_base())

    def _publish_status(self):
        status = self.robot.task_status()
        status.update(self.statistics())
        status['running'] = self.running
        self.listener.on_status(status)

    def statistics(self):
        """Seconds since the last heartbeat (None: none yet). Measured rates: cloth sim steps per second of tick time (recent ticks that stepped the cloth), tick
        durations, and robot time over wall time across the recent running ticks (1.0 = keeping up with real
        time; below 1 the robot runs in slow motion because the cloth physics cannot keep up)."""
        stats = {}
        with self._lock:
            heartbeat = self._last_heartbeat_s
        stats['heartbeat_age_s'] = None if heartbeat is None else round(time.monotonic() - heartbeat, 3)
        seconds = sum(s for s, _ in self._stepping_ticks)
        if seconds > 0:
            stats['sim_steps_per_s'] = round(sum(n for _, n in self._stepping_ticks) / seconds, 1)
        if self._tick_seconds:
            stats['tick_ms_median'] = round(1000 * float(np.median(self._tick_seconds)), 2)
            stats['tick_ms_max'] = round(1000 * float(np.max(self._tick_seconds)), 2)
        window = self._clock_window
        if len(window) >= 2 and window[-1][0] - window[0][0] > 0.5:
            stats['real_time_factor'] = round((window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0]), 3)
        return stats
