"""Command guard (issue 7): the last check between any controller and the robot.

A bimanual target (2, 3) is safe when all rules hold:
- finite: every coordinate (current and target) is finite;
- workspace: each target lies inside the configured axis-aligned workspace box;
- step: each gripper moves at most delta_max from its current position;
- clearance: each target keeps at least ``clearance`` from every point of the latest body cloud, and the
  straight path to it never comes closer than min(clearance, the gripper's current distance) (so a gripper
  that is already too close may only move away);
- gripper_distance: the two targets are between gripper_distance_min and gripper_distance_max apart (the
  garment is neither torn apart nor bunched up).
Without a finite, non-empty body cloud the clearance cannot be verified and every target fails.

``rule_violations`` evaluates the rules for B candidates at once; the MPC's safety filter calls the very
same function (with slightly tightened limits), so anything the MPC picks passes the guard.
"""
from dataclasses import dataclass, replace

import numpy as np

RULES = ('finite', 'workspace', 'step', 'clearance', 'gripper_distance')


@dataclass(frozen=True)
class SafetyLimits:
    workspace_min: np.ndarray   # (3,) in the units of the positions checked
    workspace_max: np.ndarray   # (3,)
    delta_max: float
    clearance: float
    gripper_distance_min: float
    gripper_distance_max: float

    def __post_init__(self):
        lo = np.asarray(self.workspace_min, dtype=np.float64).reshape(3)
        hi = np.asarray(self.workspace_max, dtype=np.float64).reshape(3)
        object.__setattr__(self, 'workspace_min', lo)
        object.__setattr__(self, 'workspace_max', hi)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise ValueError(f'workspace box needs finite min < max, got {lo} / {hi}')
        if not self.delta_max > 0 or not self.clearance >= 0:
            raise ValueError(f'delta_max must be > 0 and clearance >= 0, got {self.delta_max}, {self.clearance}')
        if not 0 <= self.gripper_distance_min < self.gripper_distance_max:
            raise ValueError('gripper distance range needs 0 <= min < max, got '
                             f'[{self.gripper_distance_min}, {self.gripper_distance_max}]')

    def with_extra_clearance(self, extra, sample_gap=0.0):
        """The same limits with the clearance grown by ``extra`` (how far the body may be nearer than its cloud
        says: a moving body's speed x reaction time, a perceived surface's error), and then by ``sample_gap``,
        how far along the surface a point of it may lie from the cloud's nearest sample. The gap is composed
        at right angles: a point ``c`` off a surface that is flat across the gap is at most sqrt(c^2 + gap^2)
        from a sample, so keeping that from the samples keeps ``c`` from the surface."""
        extra, sample_gap = float(extra), float(sample_gap)
        if not (np.isfinite(extra) and extra >= 0 and np.isfinite(sample_gap) and sample_gap >= 0):
            raise ValueError(f'extra clearance and sample gap must be finite and >= 0, got {extra}, {sample_gap}')
        if extra == 0 and sample_gap == 0:
            return self
        return replace(self, clearance=float(np.hypot(self.clearance + extra, sample_gap)))

    def tightened(self, margin):
        """Limits shrunk by a relative margin, so float rounding can never turn a pass into a guard failure."""
        inset = margin * (self.workspace_max - self.workspace_min)
        return replace(self, workspace_min=self.workspace_min + inset, workspace_max=self.workspace_max - inset,
                       delta_max=self.delta_max * (1 - margin), clearance=self.clearance * (1 + margin) + margin,
                       gripper_distance_min=self.gripper_distance_min * (1 + margin) + margin,
                       gripper_distance_max=self.gripper_distance_max * (1 - margin))


def finite_body(body_points):
    """The finite rows of a body cloud as (K, 3) float64 (K may be 0)."""
    body = np.asarray(body_points, dtype=np.float64)
    if body.ndim != 2 or body.shape[-1] != 3:
        return np.zeros((0, 3))
    return body[np.all(np.isfinite(body), axis=1)]


def segment_distances(start, ends, points):
    """Min distance from points (K, 3) to segments start -> ends[b], for ends (B, 3): returns (B,)."""
    direction = ends - start                                          # (B, 3)
    length2 = np.maximum((direction ** 2).sum(-1), 1e-300)            # (B,)
    rel = points - start                                              # (K, 3)
    t = np.clip((direction @ rel.T) / length2[:, None], 0.0, 1.0)     # (B, K)
    closest = start + t[..., None] * direction[:, None, :]           # (B, K, 3)
    return np.sqrt(((closest - points) ** 2).sum(-1)).min(axis=-1)


def _clearance_violations(current, targets, body, clearance):
    """(B,) True where a target or its straight path comes too close to the body cloud."""
    n = targets.shape[0]
    violated = np.zeros(n, dtype=bool)
    for gripper in range(2):
        start, ends = current[gripper], targets[:, gripper]
        step = np.linalg.norm(ends - start, axis=-1)
        current_distance = np.sqrt(((body - start) ** 2).sum(-1))
        # Only points within clearance + the longest step of the start can be within clearance of any path.
        reach = clearance + float(step.max(initial=0.0))
        near = body[current_distance <= reach * (1 + 1e-9) + 1e-12]
        if len(near) == 0:
            continue
        target_distance = np.sqrt(((ends[:, None, :] - near[None]) ** 2).sum(-1)).min(axis=-1)
        path_distance = segment_distances(start, ends, near)
        allowed_path = min(clearance, float(current_distance.min()))
        violated |= (target_distance < clearance) | (path_distance < allowed_path)
    return violated


def rule_violations(limits, current, targets, body_points):
    """Evaluate every rule for B candidate targets.

    current: (2, 3); targets: (B, 2, 3) or (2, 3); body_points: (N_b, 3).
    Returns {rule: (B,) bool, True = violated} for the rules in RULES.
    """
    current = np.asarray(current, dtype=np.float64).reshape(2, 3)
    targets = np.asarray(targets, dtype=np.float64)
    if targets.ndim == 2:
        targets = targets[None]
    if targets.shape[1:] != (2, 3):
        raise ValueError(f'targets must be (B, 2, 3), got {targets.shape}')
    n = targets.shape[0]
    finite = np.all(np.isfinite(targets), axis=(1, 2)) & bool(np.all(np.isfinite(current)))
    violations = {'finite': ~finite}
    # Non-finite candidates are replaced by the current pose for the arithmetic; they fail anyway.
    safe_targets = np.where(finite[:, None, None], targets, np.nan_to_num(current)[None])
    safe_current = np.nan_to_num(current)
    outside = (safe_targets < limits.workspace_min) | (safe_targets > limits.workspace_max)
    violations['workspace'] = outside.any(axis=(1, 2))
    step = np.linalg.norm(safe_targets - safe_current, axis=-1)
    violations['step'] = (step > limits.delta_max).any(axis=-1)
    body = finite_body(body_points)
    if len(body) == 0:
        violations['clearance'] = np.ones(n, dtype=bool)
    else:
        violations['clearance'] = _clearance_violations(safe_current, safe_targets, body, limits.clearance)
    spread = np.linalg.norm(safe_targets[:, 0] - safe_targets[:, 1], axis=-1)
    violations['gripper_distance'] = (spread < limits.gripper_distance_min) | (spread > limits.gripper_distance_max)
    return violations


def safe_mask(limits, current, targets, body_points):
    """(B,) True where a candidate passes every rule."""
    violations = rule_violations(limits, current, targets, body_points)
    return ~np.logical_or.reduce([violations[rule] for rule in RULES])


@dataclass(frozen=True)
class GuardVerdict:
    ok: bool
    violated: tuple      # names of the failed rules
    reasons: tuple       # one human-readable sentence per failed rule

    def __bool__(self):
        return self.ok


class CommandGuard:
    """Checks one bimanual target; ``gate`` returns the target only when it passes."""

    def __init__(self, limits):
        self.limits = limits

    def check(self, current_grippers, targets, body_points):
        try:
            current = np.asarray(current_grippers, dtype=np.float64).reshape(2, 3)
            target = np.asarray(targets, dtype=np.float64).reshape(2, 3)
        except (TypeError, ValueError) as exc:
            return GuardVerdict(False, ('finite',), (f'malformed command or gripper pose: {exc}',))
        violations = rule_violations(self.limits, current, target[None], body_points)
        failed = tuple(rule for rule in RULES if violations[rule][0])
        return GuardVerdict(not failed, failed, tuple(self._explain(rule, current, target, body_points)
                                                       for rule in failed))

    def gate(self, current_grippers, targets, body_points):
        """(targets or None, verdict): a failing target is never passed on."""
        verdict = self.check(current_grippers, targets, body_points)
        return (np.asarray(targets, dtype=np.float64).reshape(2, 3) if verdict.ok else None), verdict

    def _explain(self, rule, current, target, body_points):
        limits = self.limits
        if rule == 'finite':
            return 'command or gripper pose has non-finite coordinates'
        if rule == 'workspace':
            return (f'target outside workspace box [{np.round(limits.workspace_min, 3).tolist()}, '
                    f'{np.round(limits.workspace_max, 3).tolist()}]: {np.round(target, 3).tolist()}')
        if rule == 'step':
            step = np.linalg.norm(target - current, axis=-1)
            return f'gripper step {np.round(step, 4).tolist()} exceeds delta_max {limits.delta_max:g}'
        if rule == 'clearance':
            body = finite_body(body_points)
            if len(body) == 0:
                return 'no valid body cloud: clearance cannot be verified'
            distance = np.sqrt(((target[:, None, :] - body[None]) ** 2).sum(-1)).min(axis=-1)
            return (f'target or its path closer to the body than clearance {limits.clearance:g} '
                    f'(target distances {np.round(distance, 4).tolist()})')
        spread = float(np.linalg.norm(target[0] - target[1]))
        return (f'gripper distance {spread:.4f} outside [{limits.gripper_distance_min:g}, '
                f'{limits.gripper_distance_max:g}]')
