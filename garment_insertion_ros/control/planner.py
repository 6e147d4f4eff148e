"""The planner's cycle without ROS (mpc_node converts messages and publishes; this decides).

Each cycle, from the newest inputs (``PlannerInputs``):
1. watchdogs (control/watchdog.py): stale opening, gripper pose or body cloud, no body, a body far from the
   task's axis, grippers that do not follow the last command -> hold (not an episode decision);
2. a refusal of the last target by the robot (lock-step) -> EpisodeRules.robot_refused; a target it never
   reported receiving within ``command_ack_timeout_s`` ends the episode as ``robot_unresponsive`` (the planner
   would otherwise hold for ever with the arms where they are);
3. the step gate: wait until the robot executed the last command and came to rest, and an opening observed
   after that came in (``SettledGate`` with a robot that reports it, else ``StepGate``); after a move that
   follows the body, until the arms arrived (the offline evaluation does not settle those either); while
   the cloth settles with the arms at rest, a body moving fast goes on to the rules at once (a follow, a
   back-out move or a wait; a planned move still waits for the settling);
4. the episode's rules (control/episode.py) with the body's state (control/motion.py) estimated from the
   body clouds (a still body is planned around as its captured cloud, the clearance grown by the most the
   tracker's noise floors let a point move): success or budget ends it, a fast body waits, a withdrawing
   one gets a back-out move, else the controller decides (under a lock: a restart resets it only between
   decisions) and the rules review its target through the command guard.
``cycle`` returns a ``CycleResult``; a target in it goes out only if the caller calls ``published`` (an
e-stop or restart in between discards it).
"""
import threading
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.control.context import move_reach
from garment_insertion_ros.control.episode import EpisodeRules, Step
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.control.motion import BodyStateEstimator
from garment_insertion_ros.control.watchdog import (WAITING_FOR_OPENING, SettledGate, StepGate,
                                                    clock_mismatch_reason, staleness_reason, tracking_reason)


MAX_REFUSALS_KEPT = 100   # perception's refused frames remembered (far more than evaluation.max_lost_frames)


def _non_negative(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value) and value >= 0


@dataclass
class PlannerInputs:
    """The newest of every input; ``*_received_s`` on the planner's clock, ``*_stamp_ns`` the messages'."""
    opening: np.ndarray = None
    opening_stamp_ns: int = None
    opening_received_s: float = None
    body: np.ndarray = None
    body_stamp_ns: int = None
    body_received_s: float = None
    grippers: np.ndarray = None
    grippers_stamp_ns: int = None
    grippers_received_s: float = None
    robot_motion: dict = None      # the robot's latest motion status (lock-step)
    robot_command: dict = None     # the robot's latest command status (lock-step)
    body_margin: float = 0.0       # how far the body cloud may be off (perception's body_clearance_margin_m)
    body_sample_gap: float = 0.0   # the part of it that is the gap between its points (body_sample_gap_m)
    refused_stamps_ns: tuple = ()  # stamps of the camera frames perception refused since the last one it took
    last_refusal: str = ''         # perception's reason for the last refused frame

    def note_perception_status(self, status, kept=MAX_REFUSALS_KEPT):
        """perception_node's status (a JSON object) into the inputs: its body margin and the sample gap within
        it (none from a perception that does not report one: the whole margin is added), and whether the camera
        frame it is about (``stamp_ns``) was refused (``reason``) or taken; the last ``kept`` refusals are kept."""
        margin = status.get('body_clearance_margin_m')
        if _non_negative(margin):
            self.body_margin = float(margin)
            gap = status.get('body_sample_gap_m')
            self.body_sample_gap = min(float(gap), self.body_margin) if _non_negative(gap) else 0.0
        stamp_ns = status.get('stamp_ns')
        if not isinstance(stamp_ns, int):   # not a status about one camera frame
            return
        if status.get('reason'):
            self.refused_stamps_ns = (self.refused_stamps_ns + (stamp_ns,))[-kept:]
            self.last_refusal = f"{status['reason']}: {status.get('last_error') or ''}"
        else:
            self.refused_stamps_ns, self.last_refusal = (), ''


@dataclass
class PlannerLimits:
    perception_max_age_s: float = 1.0
    body_max_age_s: float = 0.0          # 0: a body cloud of any age (a body captured once)
    body_max_offset: float = 0.15
    tracking_tolerance: float = 0.02
    motion_timeout_s: float = 5.0
    command_ack_timeout_s: float = 10.0  # lock-step: a target the robot never reports is lost; 0 = wait forever
    arrival_tolerance: float = 0.005
    settle_time_s: float = 0.2


@dataclass
class CycleResult:
    """``state``: 'moving' (a target to publish, or waiting for the robot), 'holding' or 'done'."""
    state: str
    reason: str = None
    targets: np.ndarray = None
    stamp_ns: int = None          # the opening's stamp: the target was planned from it
    decision: object = None
    step: object = None
    retreat: bool = False
    status: dict = field(default_factory=dict)


def axis_offset(points, task):
    """Distance of the cloud's centroid from the task's body axis line."""
    relative = points.mean(axis=0) - task.axis_origin
    along = relative @ task.axis_direction
    return float(np.linalg.norm(relative - along * task.axis_direction))


class PlanningCycle:
    def __init__(self, task, config, controller, limits, lock_step=True, seed=0, retry_errors=(), perceived=False):
        """``retry_errors``: exceptions of ``controller.act`` that mean "ask again later" (a dynamics reply
        missed): the cycle holds and the controller's random state is put back, so the retry samples the
        same candidates."""
        self.task, self.config, self.controller, self.limits = task, config, controller, limits
        self.perceived = perceived            # observations from a camera (EpisodeRules' success margin)
        self.max_lost_frames = int(config['evaluation']['max_lost_frames'])
        self.seed = seed
        self.retry_errors = tuple(retry_errors)
        self.lock = threading.Lock()          # act() and reset() never overlap
        self.gate = StepGate(limits.arrival_tolerance, limits.settle_time_s)
        self.settled_gate = SettledGate() if lock_step else None
        self.bodies = BodyStateEstimator.from_config(config['motion'], task.scale, perceived=perceived)
        self.counts = {'published': 0, 'guard_rejections': 0, 'holds': 0, 'robot_refusals': 0, 'retreats': 0,
                       'follows': 0, 'motion_waits': 0}
        self.rules = None
        self.result = None
        self.fresh_after_s = None
        with self.lock:
            controller.reset(seed)

    def restart(self, now_s):
        """A new episode from the current state (call between cycles, in the planner's thread)."""
        with self.lock:
            self.controller.reset(self.seed)
        self.gate.clear()
        if self.settled_gate is not None:
            self.settled_gate.clear()
        self.bodies.reset()
        self.rules, self.result = None, None
        self.fresh_after_s = now_s     # plan only from an opening received after this

    def stop_motion(self):
        """An e-stop: forget the command the gates wait on (the robot halted short of it)."""
        self.gate.clear()
        if self.settled_gate is not None:
            self.settled_gate.clear()

    # ---- the cycle --------------------------------------------------------------------------------------
    def hold_reasons(self, inputs, now_s):
        limits, reasons = self.limits, []
        reasons.append(staleness_reason('opening', inputs.opening_received_s, now_s, limits.perception_max_age_s))
        reasons.append(clock_mismatch_reason('opening', inputs.opening_stamp_ns, inputs.opening_received_s))
        reasons.append(staleness_reason('gripper pose', inputs.grippers_received_s, now_s,
                                        limits.perception_max_age_s))
        if inputs.body is None:
            reasons.append('no body cloud received yet')
        else:
            if limits.body_max_age_s > 0:
                reasons.append(staleness_reason('body cloud', inputs.body_received_s, now_s, limits.body_max_age_s))
            offset = axis_offset(inputs.body, self.task)
            if offset > limits.body_max_offset:
                reasons.append(f'body cloud centroid is {offset:.3f} m from the expected body axis '
                               f'(body_max_offset {limits.body_max_offset:.3f} m)')
        if self.settled_gate is not None and inputs.robot_motion is None:
            reasons.append('no robot/motion_status received yet (a robot that does not publish it needs '
                           'wait_for_robot_settled:=false)')
        reasons.append(tracking_reason(inputs.grippers, self.gate.command, limits.tracking_tolerance,
                                       self.gate.seconds_since_command(now_s), limits.motion_timeout_s))
        return [r for r in reasons if r]

    def _refusal(self, report):
        """The robot's reason when it refused the target we wait on (lock-step), else None."""
        if self.settled_gate is None or report is None or self.settled_gate.command_stamp_ns is None:
            return None
        if report.get('stamp_ns') != self.settled_gate.command_stamp_ns:
            return None
        if report.get('accepted'):
            if self.rules is not None:
                self.rules.robot_accepted()
            return None
        return str(report.get('reason') or 'no reason given')

    def _waiting_for(self, inputs, now_s):
        if self.settled_gate is not None:
            waiting = self.settled_gate.waiting_for(inputs.robot_motion, inputs.opening_stamp_ns,
                                                    inputs.grippers_stamp_ns)
        else:
            ready = self.gate.ready(inputs.grippers, inputs.opening_stamp_ns * 1e-9, now_s)
            waiting = None if ready else 'the grippers to arrive and settle'
        if not waiting and self.fresh_after_s is not None and inputs.opening_received_s < self.fresh_after_s:
            waiting = 'an opening received after the restart'
        return waiting

    def _arms_at_rest(self, inputs):
        """Lock-step: the robot executed the last command and only the cloth is still settling; an opening and
        gripper poses observed since."""
        if self.settled_gate is None or inputs.robot_motion is None or inputs.robot_motion.get('phase') != 'settling':
            return False
        arrived = SettledGate(self.settled_gate.command_stamp_ns, arrival_only=True)
        return arrived.waiting_for(inputs.robot_motion, inputs.opening_stamp_ns, inputs.grippers_stamp_ns) is None

    def _done(self):
        return CycleResult('done', None, status={'result': self.result})

    def _end(self, step):
        self.result = 'success' if not step.failure else step.failure
        return CycleResult('done', step.reason if step.failure else None, step=step,
                           status={'result': self.result, 'end_reason': step.reason})

    def _perception_lost(self, inputs, now_s):
        """Why the episode cannot go on blind, or None: perception refused more frames in a row than
        ``evaluation.max_lost_frames`` while the planner needs a new opening - its opening gone stale, or (lock-step)
        every frame since the robot settled refused (the offline evaluation's perception_lost,
        perception/sim_observer.py). Not before the first decision: frames refused while the stack starts (no
        CameraInfo or camera pose yet) end nothing."""
        if self.rules is None or not self.rules.decisions or not inputs.refused_stamps_ns:
            return None
        if staleness_reason('opening', inputs.opening_received_s, now_s, self.limits.perception_max_age_s):
            refused = len(inputs.refused_stamps_ns)
        elif self._waiting_for(inputs, now_s) == WAITING_FOR_OPENING:
            since = inputs.robot_motion['stamp_ns']      # refusals while the cloth still moved do not count
            refused = sum(1 for stamp in inputs.refused_stamps_ns if stamp >= since)
        else:
            return None
        if refused <= self.max_lost_frames:
            return None
        return f'perception found no opening in {refused} frames in a row (last: {inputs.last_refusal})'

    def _unacknowledged(self, inputs, now_s):
        """Lock-step: why the last target counts as lost, or None - neither the robot's motion status nor its
        command status has echoed its stamp ``command_ack_timeout_s`` after it was published (a robot that
        received it reports it at once, accepted or refused)."""
        timeout = self.limits.command_ack_timeout_s
        gate = self.settled_gate
        if timeout <= 0 or gate is None or gate.command_stamp_ns is None or self.gate.command_time_s is None:
            return None
        motion = inputs.robot_motion or {}
        report = inputs.robot_command or {}
        if gate.command_stamp_ns in (motion.get('last_command_stamp_ns'), report.get('stamp_ns')):
            return None
        waited = self.gate.seconds_since_command(now_s)
        if waited <= timeout:
            return None
        return (f'the robot has not reported the last target {waited:.1f} s after it was published '
                f'(command_ack_timeout_s {timeout:g}): it never arrived, or the robot stopped reporting')

    def cycle(self, inputs, now_s, extra_reasons=()):
        if self.result is not None:
            return self._done()
        lost = self._perception_lost(inputs, now_s)
        if lost:
            return self._end(Step('end', lost, failure='perception_lost'))
        unacknowledged = self._unacknowledged(inputs, now_s)
        if unacknowledged:
            return self._end(Step('end', unacknowledged, failure='robot_unresponsive'))
        reasons = list(extra_reasons) + self.hold_reasons(inputs, now_s)
        if reasons:
            return CycleResult('holding', '; '.join(reasons))
        body = np.asarray(inputs.body, dtype=np.float64)
        state = self.bodies.update(body, (inputs.body_stamp_ns or 0) * 1e-9)
        if self.rules is None:
            self.rules = EpisodeRules(self.task, self.config, self.bodies.captured, perceived=self.perceived)
        refusal = self._refusal(inputs.robot_command)
        if refusal:
            self.settled_gate.clear()
            self.counts['robot_refusals'] += 1
            step = self.rules.robot_refused(refusal)
            status = {'last_robot_refusal': refusal}
            if step.kind == 'end':
                return self._end(step)
            return CycleResult('holding', step.reason, status=status)
        waiting = self._waiting_for(inputs, now_s)
        shift = float(np.linalg.norm(body.mean(axis=0) - self.bodies.captured.mean(axis=0)))
        body_status = {'body_speed': round(state.max_speed(body), 4) if state else 0.0, 'body_shift': round(shift, 4)}
        # While the cloth settles after a move, the arms are at rest: a body moving fast meanwhile is followed
        # (or backed out of) at once, not after the settling it keeps from ending.
        watching = bool(waiting) and self._arms_at_rest(inputs) and self.rules.motion.moving_fast(state, body)
        if waiting and not watching:
            return CycleResult('moving', None, status={'waiting_for': waiting, **body_status})
        status = {'waiting_for': None, **body_status}
        margin, gap = inputs.body_margin or 0.0, inputs.body_sample_gap or 0.0
        reach = move_reach(self.config['guard'], self.task.scale) + margin
        planned_body, still_clearance = self.bodies.planning_cloud(body, inputs.grippers, reach)
        status['still_body_clearance'] = round(still_clearance, 4)
        obs = Observation(inputs.opening, planned_body, inputs.grippers,
                          extra_clearance=margin - gap + still_clearance, sample_gap=gap)
        step = self.rules.next_step(obs, state, now_s)
        if watching and step.kind == 'decide':     # the body slowed down: a planned move waits for the settling
            return CycleResult('moving', None, status={'waiting_for': waiting, **body_status})
        if step.assessment is not None:
            status.update(coverage=round(step.assessment.coverage, 4), depth=round(step.assessment.depth_quantile, 4))
        if step.kind == 'end':
            result = self._end(step)
            result.status.update(status)
            return result
        if step.kind == 'wait':
            self.counts['motion_waits'] += 1
            return CycleResult('holding', step.reason, status=status)
        decision = None
        if step.kind == 'decide':
            planned = step.observation     # the clearance review() keeps from the world's body cloud
            status['clearance'] = round(self.rules.guard(obs.body, planned.extra_clearance,
                                                         planned.sample_gap).limits.clearance, 4)
            rng_state = _random_state(self.controller)
            try:
                with self.lock:
                    decision = self.controller.act(step.observation)
            except self.retry_errors as exc:
                _restore_random_state(self.controller, rng_state)
                return CycleResult('holding', str(exc), status=status)
            step = self.rules.review(obs, decision, step, state)
            if step.kind == 'end':
                result = self._end(step)
                result.status.update(status)
                return result
            if step.kind == 'wait':
                self.counts['holds'] += 1
                self.counts['guard_rejections'] = self.rules.guard_rejections
                return CycleResult('holding', step.reason, status=status)
        return CycleResult('moving', step.reason or None, targets=step.targets, stamp_ns=inputs.opening_stamp_ns,
                           decision=decision, step=step, retreat=step.retreat, status=status)

    def published(self, result, now_s):
        """The target of ``result`` went out: the gates wait for it, the episode counts it."""
        self.gate.commanded(result.targets, now_s)
        if self.settled_gate is not None:
            # the robot echoes the target's stamp; a follow move waits for the arms only, as offline
            self.settled_gate.commanded(result.stamp_ns, arrival_only=result.step.follow)
        self.rules.executed(result.step)
        self.counts['published'] += 1
        self.counts['retreats'], self.counts['follows'] = self.rules.retreats, self.rules.follows

    @property
    def step(self):
        """Decisions taken in this episode (holds included): what the step budget counts."""
        return 0 if self.rules is None else self.rules.decisions


def latency_stages(stamp, received, cycle_start, frame_to_target_ms, timings, dynamics_timings):
    """Where the frame -> target latency went (ms): the frame's trip through perception to this node, the
    wait for the planning cycle, the controller's stages with the dynamics round trip split up (remote),
    and the rest (watchdogs, success rule, guard, publication)."""
    stages = {'frame_to_receive_ms': (received - stamp) * 1e3, 'receive_to_cycle_ms': (cycle_start - received) * 1e3}
    stages.update({f'controller_{k}': v for k, v in timings.items() if k != 'total_ms'})
    stages.update({f'dynamics_{k}': v for k, v in dynamics_timings.items()})
    stages['other_ms'] = frame_to_target_ms - (cycle_start - stamp) * 1e3 - timings.get('total_ms', 0.0)
    return {k: round(v, 2) for k, v in stages.items()}


def _random_state(controller):
    """The controller's numpy Generator state (the MPC's candidate sampling), or None if it has none."""
    rng = getattr(controller, 'rng', None)
    return rng.bit_generator.state if rng is not None and hasattr(rng, 'bit_generator') else None


def _restore_random_state(controller, state):
    if state is not None:
        controller.rng.bit_generator.state = state
