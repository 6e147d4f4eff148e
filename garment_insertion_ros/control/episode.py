"""One closed-loop insertion trial: controller -> command guard -> simulator, until success or failure.

Success and failure reasons follow control/success.py. A hold (no target) consumes one decision of the
step budget; ``max_consecutive_holds`` holds in a row end the trial (the controller is stuck).
"""
import time
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.control.context import task_safety_limits
from garment_insertion_ros.control.guard import CommandGuard
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.control.success import SuccessRule


@dataclass
class EpisodeResult:
    success: bool
    failure: str = ''            # one of success.FAILURE_REASONS when not successful
    steps: int = 0               # decisions taken (holds included)
    moves: int = 0               # commands executed
    holds: int = 0
    decision_ms: list = field(default_factory=list)
    # Per executed model-based move: mean distance (normalised units) between the opening the model
    # predicted for the chosen action and the one observed after it - how well the model knows this scene.
    prediction_errors: list = field(default_factory=list)
    coverage: float = 0.0        # final coverage of the target-level cross-section
    depth_quantile: float = 0.0  # final depth quantile of the opening
    detail: str = ''             # guard reasons, hold reason, ...
    openings: list = field(default_factory=list)   # (N_o, 3) per step, when recorded
    grippers: list = field(default_factory=list)   # (2, 3) per step, when recorded
    strains: list = field(default_factory=list)    # the simulator's largest edge strain per move, when recorded


# Above this strain (relative stretch) the simulator has exploded; below it the cloth was really
# over-stretched (the env flags both as ``blowup`` once the scene's strain limit is passed).
EXPLOSION_STRAIN = 1.0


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


def _classify_strain_failure(step, assessment):
    """(failure, detail) for a move the simulator flagged: over-stretched while caught, or a blow-up."""
    return classify_strain_failure(getattr(step, 'max_strain', float('inf')), assessment.touching)


def _observe(env):
    return Observation(env.opening_points(), env.body_points(), env.gripper_positions())


def run_episode(env, controller, task, config, seed, record=False):
    """Reset env and controller with ``seed`` and run one trial within task.step_budget decisions."""
    env.reset(seed)
    controller.reset(seed)
    obs = _observe(env)
    rule = SuccessRule(task, obs.body, config['success'])
    guard = CommandGuard(task_safety_limits(config['guard'], task, obs.body))
    max_holds = int(config['evaluation']['max_consecutive_holds'])
    result = EpisodeResult(success=False)
    consecutive_holds = 0

    def remember(observation):
        if record:
            result.openings.append(observation.opening.copy())
            result.grippers.append(observation.grippers.copy())

    def finish(failure, detail=''):
        assessment = rule.assess(obs.opening) if np.all(np.isfinite(obs.opening)) else None
        if assessment is not None:
            result.coverage, result.depth_quantile = assessment.coverage, assessment.depth_quantile
        if failure is None:
            failure = rule.failure_reason(assessment) if assessment is not None else 'blowup'
        result.failure, result.detail = failure, detail
        return result

    remember(obs)
    for _ in range(task.step_budget):
        result.steps += 1
        start = time.perf_counter()
        decision = controller.act(obs)
        result.decision_ms.append((time.perf_counter() - start) * 1e3)
        if decision.targets is None:
            result.holds += 1
            consecutive_holds += 1
            if consecutive_holds >= max_holds:
                return finish(None, f'held {consecutive_holds} times: {decision.info.get("reason", "")}')
            continue
        consecutive_holds = 0
        targets, verdict = guard.gate(obs.grippers, decision.targets, obs.body)
        if targets is None:
            return finish('unsafe', '; '.join(verdict.reasons))
        step = env.move_grippers(targets)
        result.moves += 1
        if record:
            result.strains.append(float(getattr(step, 'max_strain', float('nan'))))
        obs = _observe(env)
        remember(obs)
        predicted = decision.info.get('predicted_opening')
        if predicted is not None and np.all(np.isfinite(obs.opening)):
            gap = np.linalg.norm(np.asarray(predicted, float) - obs.opening, axis=-1).mean()
            result.prediction_errors.append(float(gap) / task.scale)
        if not np.all(np.isfinite(obs.opening)):
            return finish('blowup', 'non-finite opening')
        if getattr(step, 'blowup', False):
            return finish(*_classify_strain_failure(step, rule.assess(obs.opening)))
        assessment = rule.assess(obs.opening)
        if assessment.success:
            result.success = True
            result.coverage, result.depth_quantile = assessment.coverage, assessment.depth_quantile
            return result
    return finish(None, 'step budget used up')
