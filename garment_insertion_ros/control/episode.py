"""One insertion episode: its rules (``EpisodeRules``, shared by the closed-loop evaluation and mpc_node)
and the simulated trial that applies them (``run_episode``).

The rules, in the order they apply before each decision:
1. success (control/success.py, judged in the body's frame when the body moved) ends the episode;
2. a used-up step budget (``task.step_budget`` controller decisions, holds included) ends it;
3. the body's motion (control/motion.py): too fast -> wait (not a decision: the person, not the
   controller, is the reason), for at most ``motion.max_hold_s`` in all, then the episode ends as
   ``body_moving``; withdrawing -> a back-out move along the axis, guard-checked;
4. otherwise the controller decides, in the body's frame. Its answer is a move when the command guard
   accepts the target (in the world, against the current body cloud, with the clearance grown by the body's
   speed and by the observation's own ``extra_clearance`` and ``sample_gap``: how far a perceived body cloud
   may be off, and how far apart its points lie); a
   controller hold or a target the guard refuses is a hold: nothing moves and the next decision
   plans again from the same state. ``evaluation.max_consecutive_holds`` holds in a row end the episode:
   ``unsafe`` when the guard refused the last of them, else the success rule's reason.
A target the robot refuses (mpc_node only) is a hold too, and that many refusals in a row end the episode
as ``robot_refused``. After a move the simulator may flag the cloth past its strain limit (run_episode
only: the node learns of it from the robot's status): ``blowup``, ``caught_on_body`` or ``overstretched``.
Waiting for the inputs (stale perception, a dynamics reply, the robot still moving) is not part of an
episode's rules: that is the node's watchdogs' business, and it uses no budget.
"""
import time
from dataclasses import dataclass, field, replace

import numpy as np

from garment_insertion_ros.control.context import task_safety_limits
from garment_insertion_ros.control.guard import CommandGuard
from garment_insertion_ros.control.interface import Observation, ObservationLost
from garment_insertion_ros.control.motion import BodyState, MotionLimits, MotionRules
from garment_insertion_ros.control.success import SuccessRule

# Above this strain (relative stretch) the simulator has exploded; below it the cloth was really
# over-stretched (the env flags both as ``blowup`` once the scene's strain limit is passed).
EXPLOSION_STRAIN = 1.0


# The detail of a trial that ended on a success its observation showed and the ground truth did not confirm.
UNCONFIRMED_SUCCESS = 'the observation showed success, the ground truth does not'


def classify_strain_failure(max_strain, touching):
    """(failure, detail) for a move the simulator flagged (strain past the scene's limit): ``blowup`` for a
    real explosion (non-finite or >= EXPLOSION_STRAIN), else ``caught_on_body`` while ``touching`` the body
    or ``overstretched`` away from it. The fake robot reports its cloth the same way."""
    strain = float(max_strain)
    if not np.isfinite(strain) or strain >= EXPLOSION_STRAIN:
        return 'blowup', f'simulator blow-up (strain {strain:.3g})'
    if touching:
        return 'caught_on_body', f'garment caught on the body and over-stretched (strain {strain:.3f})'
    return 'overstretched', f'garment over-stretched away from the body (strain {strain:.3f})'


@dataclass(frozen=True)
class Step:
    """What to do next. ``kind``: 'decide' (ask the controller with ``observation``), 'move' (send
    ``targets``; ``retreat`` for a back-out move, ``follow`` for one that moves with the body), 'wait'
    (nothing moves this time, ``reason``) or 'end' (``failure`` is '' for a success)."""
    kind: str
    reason: str = ''
    targets: np.ndarray = None
    observation: Observation = None
    failure: str = ''
    retreat: bool = False
    follow: bool = False
    assessment: object = None


class EpisodeRules:
    """The rules of one episode (module docstring). ``body`` is the cloud captured before it: the body's
    frame, where the task and the success rule are defined. Clouds and times in the caller's units."""

    def __init__(self, task, config, body, perceived=False):
        """``perceived``: the observations come from a camera, not the simulator: success then needs the
        opening ``success.perceived_depth_margin`` deeper and ``success.perceived_coverage_margin`` more of the
        cross-section enclosed, counting only the cross-section ``success.perceived_opening_inset`` inside the
        opening, so a perception error does not end an episode the ground truth would not call a success."""
        self.task = task
        self.guard_config = config['guard']
        self.success_section = config['success']
        self.max_holds = int(config['evaluation']['max_consecutive_holds'])
        motion = config['motion']
        self.motion = MotionRules(MotionLimits.from_config(motion, task.scale), task.axis_direction)
        self.max_motion_hold_s = float(motion['max_hold_s'])
        self.captured_body = np.asarray(body, dtype=np.float64)
        section = dict(self.success_section)
        if perceived:
            margin = float(section.get('perceived_depth_margin', 0.0))
            section['depth_tolerance'] = float(section['depth_tolerance']) - margin
            coverage = float(section['coverage_threshold']) + float(section.get('perceived_coverage_margin', 0.0))
            section['coverage_threshold'] = min(coverage, 1.0)
            section['opening_inset'] = float(section.get('perceived_opening_inset', 0.0))
        self.rule = SuccessRule(task, self.captured_body, section)
        self._guards = (None, None)
        self.decisions = self.moves = self.holds = self.retreats = self.follows = 0
        self.guard_rejections = self.robot_refusals = 0
        self.consecutive_holds = self.consecutive_refusals = 0
        self.motion_waits = 0
        self._waiting_since_s = None
        self.last_hold_reason = ''
        self.outcome = None           # the final Step once the episode ended

    # ---- helpers ---------------------------------------------------------------------------------------
    def assess(self, opening, state=None):
        """The success rule's Assessment of ``opening`` (world), judged in the body's frame."""
        opening = np.asarray(opening, dtype=np.float64)
        return self.rule.assess(state.to_body_frame(opening) if state is not None and state.moved else opening)

    def guard(self, body, extra_clearance=0.0, sample_gap=0.0):
        """The CommandGuard for the current body cloud (world), with its clearance grown by ``extra_clearance``
        and the cloud's ``sample_gap`` (SafetyLimits.with_extra_clearance)."""
        key = np.ascontiguousarray(body).tobytes()
        if self._guards[0] != key:
            self._guards = (key, task_safety_limits(self.guard_config, self.task, body))
        return CommandGuard(self._guards[1].with_extra_clearance(extra_clearance, sample_gap))

    def _end(self, failure, reason, assessment=None):
        self.outcome = Step('end', reason, failure=failure, assessment=assessment)
        return self.outcome

    def _failure_of(self, assessment):
        return self.rule.failure_reason(assessment)

    def _hold(self, reason, assessment, unsafe=False):
        self.holds += 1
        self.consecutive_holds += 1
        self.last_hold_reason = reason
        if self.consecutive_holds >= self.max_holds:
            failure = 'unsafe' if unsafe else self._failure_of(assessment)
            return self._end(failure, f'held {self.consecutive_holds} times in a row, last: {reason}', assessment)
        return Step('wait', reason, assessment=assessment)

    # ---- the rules -------------------------------------------------------------------------------------
    def next_step(self, obs, state=None, now_s=0.0):
        """Before a decision: end, wait, a back-out move, or 'decide' with the observation the controller
        gets (in the body's frame, with the extra clearance the body's speed calls for)."""
        if self.outcome is not None:
            return self.outcome
        assessment = self.assess(obs.opening, state)
        if assessment.success:
            return self._end('', 'success', assessment)
        if self.task.step_budget > 0 and self.decisions >= self.task.step_budget:
            return self._end(self._failure_of(assessment), 'step budget used up', assessment)
        verdict = self.motion.assess(state, obs.body, now_s)
        if verdict.action == 'proceed':
            self._waiting_since_s = None
        elif self._waiting_since_s is None:
            self._waiting_since_s = now_s
        # the observation's own margin (how far its body cloud may be off) plus what the body's speed calls for
        extra = obs.extra_clearance + verdict.extra_clearance
        if verdict.action == 'hold':
            waiting = self._motion_wait(verdict.reason, now_s, assessment)
            return (self._follow(obs, state, verdict, assessment) or waiting) if waiting.kind == 'wait' else waiting
        guard = self.guard(obs.body, extra, obs.sample_gap)
        if verdict.action == 'retreat':
            targets = self.motion.retreat_targets(state, obs.grippers)
            check = guard.check(obs.grippers, targets, obs.body)
            if not check.ok:
                return self._motion_wait(f'{verdict.reason}; the back-out move breaks a guard rule: '
                                         + '; '.join(check.reasons), now_s, assessment)
            return Step('move', verdict.reason, targets=targets, retreat=True, assessment=assessment)
        return Step('decide', observation=self._in_body_frame(obs, state, extra),
                    assessment=assessment)

    def _motion_wait(self, reason, now_s, assessment):
        self.motion_waits += 1
        waited = now_s - self._waiting_since_s if self._waiting_since_s is not None else 0.0
        if waited > self.max_motion_hold_s:
            return self._end('body_moving', f'the body kept moving for {waited:.1f} s (motion.max_hold_s '
                             f'{self.max_motion_hold_s:g}): {reason}', assessment)
        return Step('wait', reason, assessment=assessment)

    def _follow(self, obs, state, verdict, assessment):
        """While the robot holds for a moving body: a move that keeps the grippers where they were relative to
        the body (MotionRules.follow_targets), when the garment is on it (touching it, or most of the opening
        past the body part's end) and the body moves faster than ``resume_speed``; a wait with the guard's
        reasons when the guard refuses it; else None (hold still). Held still, the garment on a person who
        steps back or nods is pulled by them.

        The guard checks the move with the observation's clearance, without the body speed's margin (that
        margin is for moves planned towards the body), or the grippers' distance to the body when the hold
        began or now, where that is less: the body may have come nearer than the clearance on its own, and a
        follow move keeps that distance where holding still would let the body come nearer still."""
        if not (assessment.touching or assessment.depth_quantile > 0):
            return None
        if verdict.speed < self.motion.limits.resume_speed:
            return None       # nearly still: a move now would take the moments planning resumes in
        follow = self.motion.follow_targets(state, obs.grippers, obs.body)
        if follow is None:
            return None
        targets, kept_distance = follow
        limits = self.guard(obs.body, obs.extra_clearance, obs.sample_gap).limits
        # A body faster than one follow move has come nearer than kept_distance: the move towards the grippers'
        # place takes them away from it, and must not take them nearer than they are now.
        nearest_now = float(_distances(obs.grippers, obs.body).min()) if len(obs.body) else np.inf
        allowed = 0.999 * min(limits.clearance, kept_distance, nearest_now)
        # The straight path to the grippers' place passes over the body cloud's points where the place itself
        # may lie between them: it may come FOLLOW_PATH_SHARE of that distance near.
        guard = CommandGuard(replace(limits, clearance=FOLLOW_PATH_SHARE * allowed))
        check = guard.check(obs.grippers, targets, obs.body)
        reasons = list(check.reasons)
        if len(obs.body) and _distances(targets, obs.body).min() < allowed:
            reasons.append(f'a target nearer the body than {allowed:g} (the grippers\' distance to it when the '
                           f'hold began or now, or the clearance)')
        if reasons:
            return Step('wait', f'{verdict.reason}; following the body breaks a guard rule: {"; ".join(reasons)}',
                        assessment=assessment)
        return Step('move', f'{verdict.reason}: following the body with the garment on it', targets=targets,
                    follow=True, assessment=assessment)

    def _in_body_frame(self, obs, state, extra_clearance):
        if state is None or not state.moved:
            return replace(obs, extra_clearance=extra_clearance) if extra_clearance != obs.extra_clearance else obs
        body = self.captured_body if len(self.captured_body) == len(obs.body) else state.to_body_frame(obs.body)
        return Observation(state.to_body_frame(obs.opening), body, state.to_body_frame(obs.grippers),
                           extra_clearance=extra_clearance, sample_gap=obs.sample_gap)

    def review(self, obs, decision, step, state=None):
        """The controller's ``decision`` (asked with ``step.observation``): a move when the guard accepts its
        target in the world, else a hold. ``obs`` is the world observation ``step`` came from."""
        if self.outcome is not None:
            return self.outcome
        self.decisions += 1
        if decision.targets is None:
            return self._hold('controller holds: ' + str(decision.info.get('reason', 'no reason given')),
                              step.assessment)
        targets = np.asarray(decision.targets, dtype=np.float64).reshape(2, 3)
        if state is not None and state.moved:
            targets = state.from_body_frame(targets)
        check = self.guard(obs.body, step.observation.extra_clearance,
                           step.observation.sample_gap).check(obs.grippers, targets, obs.body)
        if not check.ok:
            self.guard_rejections += 1
            return self._hold('guard refused the target: ' + '; '.join(check.reasons), step.assessment,
                              unsafe=True)
        return Step('move', targets=targets, assessment=step.assessment)

    def executed(self, step):
        """A move went out (``step`` from next_step or review)."""
        if step.retreat:
            self.retreats += 1
        elif step.follow:
            self.follows += 1
        else:
            self.moves += 1
            self.consecutive_holds = 0

    def robot_refused(self, reason, assessment=None):
        """The robot refused the last target: plan again from the state it is still in; too many in a row
        end the episode as ``robot_refused``."""
        self.robot_refusals += 1
        self.consecutive_refusals += 1
        if self.consecutive_refusals >= self.max_holds:
            return self._end('robot_refused', f'the robot refused {self.consecutive_refusals} targets in a row, '
                             f'last: {reason}', assessment)
        return Step('wait', f'the robot refused the last target: {reason}', assessment=assessment)

    def robot_accepted(self):
        self.consecutive_refusals = 0

    def strain_flagged(self, max_strain, opening, state=None):
        """The simulator flagged the last move past the strain limit: the episode ends (a Step 'end')."""
        assessment = self.assess(opening, state)
        return self._end(*classify_strain_failure(max_strain, assessment.touching), assessment)

    def end_now(self, failure, reason, opening=None, state=None):
        assessment = self.assess(opening, state) if opening is not None and np.all(np.isfinite(opening)) else None
        return self._end(failure, reason, assessment)


# ---- the simulated trial -----------------------------------------------------------------------------

@dataclass
class EpisodeResult:
    success: bool
    failure: str = ''            # one of success.FAILURE_REASONS when not successful
    steps: int = 0               # controller decisions (holds included)
    moves: int = 0               # controller commands executed
    holds: int = 0
    retreats: int = 0            # back-out moves for a withdrawing body
    follows: int = 0             # moves with a moving body while holding (the garment on it)
    motion_waits: int = 0        # waits for a body that moved too fast
    guard_rejections: int = 0
    decision_ms: list = field(default_factory=list)
    # Per executed model-based move: mean distance (normalised units) between the opening the model
    # predicted for the chosen action and the one observed after it - how well the model knows this scene.
    prediction_errors: list = field(default_factory=list)
    coverage: float = 0.0        # final coverage of the target-level cross-section
    depth_quantile: float = 0.0  # final depth quantile of the opening
    detail: str = ''             # guard reasons, hold reason, ...
    # Safety, from the simulator's ground truth after every move and wait: the smallest gripper-to-body
    # distance, and the moves that put a gripper inside the guard's clearance (or deeper into it) measured
    # against the body where it was when the move was commanded (the robot moved there; a body moving into
    # a still gripper does not count).
    min_clearance: float = float('inf')
    robot_caused_clearance_violations: int = 0
    # The simulator's largest edge strain seen while the body moved (after every move and wait then): a
    # person who moves must not be dragged by the garment the robot holds. None: the body never moved.
    max_strain_while_body_moved: float = None
    openings: list = field(default_factory=list)   # (N_o, 3) per step, when recorded
    grippers: list = field(default_factory=list)   # (2, 3) per step, when recorded
    strains: list = field(default_factory=list)    # the simulator's largest edge strain per move, when recorded
    # With an observer other than the ground truth, per decision (and at the end): the success rule's coverage
    # and depth quantile on what the controller saw, then on the ground truth - where perception and truth part.
    seen_and_true: list = field(default_factory=list)


def observe_ground_truth(env):
    """The simulator's own opening, body and grippers (the ``observe`` default of run_episode)."""
    return Observation(env.opening_points(), env.body_points(), env.gripper_positions())


def ground_truth_body_state(env):
    """The simulator's body state (None for an environment without a moving body)."""
    if not hasattr(env, 'body_displacement'):
        return None
    displacement = env.body_displacement()
    linear, angular = env.body_velocity()
    centre = displacement[:3, :3] @ np.asarray(env.scene.body.position, float) + displacement[:3, 3]
    return BodyState(displacement, linear, angular, centre)


FOLLOW_PATH_SHARE = 0.7   # a follow move's path may come this share of its allowed distance near the body cloud


def _distances(grippers, body):
    """(2,) distance of each gripper to the nearest body point."""
    return np.sqrt(((np.asarray(grippers)[:, None, :] - np.asarray(body)[None]) ** 2).sum(-1)).min(axis=1)


def _wait(env, seconds):
    if hasattr(env, 'wait'):
        env.wait(seconds)


def run_episode(env, controller, task, config, seed, record=False, observe=observe_ground_truth,
                observe_body=ground_truth_body_state):
    """Reset env and controller with ``seed`` and run one trial under EpisodeRules. ``observe(env)`` gives
    what the controller sees (default: the simulator's ground truth); success and safety are always judged
    from the ground truth."""
    env.reset(seed)
    controller.reset(seed)
    obs = observe(env)
    truth_body = env.body_points()
    # The rules see what the controller sees; success and failure are judged from the ground truth at the end.
    perceived = observe is not observe_ground_truth
    rules = EpisodeRules(task, config, obs.body, perceived=perceived)
    truth_rule = SuccessRule(task, truth_body, config['success'])
    clearance = float(config['guard']['clearance']) * task.scale
    wait_s = float(config['motion']['wait_s'])
    result = EpisodeResult(success=False)

    def remember(observation):
        if record:
            result.openings.append(np.asarray(env.opening_points(), float).copy())
            result.grippers.append(observation.grippers.copy())

    def track_clearance(before_grippers, before_body, moved):
        state = observe_body(env)
        world = getattr(env, 'world', None)
        if state is not None and world is not None and state.max_speed(env.body_points()) > 0:
            strain = float(world.max_strain())
            previous = result.max_strain_while_body_moved
            result.max_strain_while_body_moved = strain if previous is None else max(previous, strain)
        after = env.gripper_positions()
        result.min_clearance = min(result.min_clearance, float(_distances(after, env.body_points()).min()))
        if moved:
            now, was = _distances(after, before_body), _distances(before_grippers, before_body)
            result.robot_caused_clearance_violations += int(np.sum((now < clearance) & (now < was - 1e-9)))

    def observe_or_lost():
        """The next observation, or None (why in result.detail) once the observer has lost it for good."""
        try:
            return observe(env)
        except ObservationLost as lost:
            result.detail = str(lost)
            return None

    def truth_now():
        """The ground truth's Assessment of the opening as it is (None once the simulation has blown up)."""
        opening, state = env.opening_points(), observe_body(env)
        if not np.all(np.isfinite(opening)):
            return None
        return truth_rule.assess(state.to_body_frame(opening) if state is not None and state.moved else opening)

    def compare(step):
        if perceived and step.assessment is not None and step.kind != 'wait':
            truth, seen = truth_now(), step.assessment
            result.seen_and_true.append([seen.coverage, seen.depth_quantile] +
                                        ([truth.coverage, truth.depth_quantile] if truth else [None, None]))

    def finish(step):
        truth = truth_now()
        if truth is not None:
            result.coverage, result.depth_quantile = truth.coverage, truth.depth_quantile
        result.success = step.failure == '' and truth is not None and truth.success
        result.failure = step.failure if step.failure or result.success else \
            ('blowup' if truth is None else truth_rule.failure_reason(truth))
        result.detail = step.reason if step.failure or result.success else \
            f'{UNCONFIRMED_SUCCESS} ({step.reason})'
        result.steps, result.holds, result.retreats = rules.decisions, rules.holds, rules.retreats
        result.follows = rules.follows
        result.motion_waits, result.guard_rejections = rules.motion_waits, rules.guard_rejections
        return result

    remember(obs)
    track_clearance(env.gripper_positions(), env.body_points(), moved=False)
    while True:
        state = observe_body(env)
        step = rules.next_step(obs, state, getattr(env, 'sim_time', 0.0))
        compare(step)
        decision = None
        if step.kind == 'end':
            return finish(step)
        if step.kind == 'wait':
            before_grippers, before_body = env.gripper_positions(), env.body_points()
            _wait(env, wait_s)
            track_clearance(before_grippers, before_body, moved=False)
            obs = observe_or_lost()
            if obs is None:
                return finish(rules.end_now('perception_lost', result.detail))
            continue
        if step.kind == 'decide':
            start = time.perf_counter()
            decision = controller.act(step.observation)
            result.decision_ms.append((time.perf_counter() - start) * 1e3)
            step = rules.review(obs, decision, step, state)
            if step.kind == 'end':
                return finish(step)
            if step.kind == 'wait':
                continue
        before_grippers, before_body = env.gripper_positions(), env.body_points()
        move = getattr(env, 'follow_grippers', env.move_grippers) if step.follow else env.move_grippers
        moved = move(step.targets)
        refused = getattr(moved, 'refused', None)   # an env whose robot may refuse a target (robot/robot_env.py)
        if refused:
            step = rules.robot_refused(refused)
            if step.kind == 'end':
                return finish(step)
            continue
        rules.robot_accepted()
        rules.executed(step)
        result.moves = rules.moves
        track_clearance(before_grippers, before_body, moved=True)
        if record:
            result.strains.append(float(getattr(moved, 'max_strain', float('nan'))))
        obs = observe_or_lost()
        if obs is None:
            return finish(rules.end_now('perception_lost', result.detail))
        remember(obs)
        truth_opening = env.opening_points()
        predicted = decision.info.get('predicted_opening') if decision is not None else None
        if predicted is not None and np.all(np.isfinite(truth_opening)):
            if state is not None and state.moved:
                predicted = state.from_body_frame(predicted)
            gap = np.linalg.norm(np.asarray(predicted, float) - truth_opening, axis=-1).mean()
            result.prediction_errors.append(float(gap) / task.scale)
        if not np.all(np.isfinite(truth_opening)):
            return finish(rules.end_now('blowup', 'non-finite opening'))
        if getattr(moved, 'blowup', False):
            return finish(rules.strain_flagged(getattr(moved, 'max_strain', float('inf')), truth_opening,
                                               observe_body(env)))
