"""Random-shooting MPC of Sec. VI (eq. 8), with the coverage cost (the paper's method) or the centroid cost
(the Sec. VII-B baseline).

Per decision: sample N candidate actions of fixed step delta -> drop those that break a guard rule
(clearance to the body, workspace, step, gripper distance) -> one batched call of the dynamics model for
the survivors -> cost of every predicted opening -> argmin. Holds (targets None) when no candidate is safe
or no prediction is finite.

Horizon 1 (the default, the paper's: it found longer horizons no better and much slower) or 2: with
``horizon: 2`` the ``horizon_branches`` cheapest first steps are each followed by
``second_step_candidates`` safe random second steps, predicted from the first step's predicted opening
(one batched call per branch), and the first step whose best second step costs least is executed.

Garment-aware (when the task names a garment's permitted strain and the section sets
``stretch_reject_fraction``): every candidate's predicted opening gives a predicted garment strain,
``strain_gain`` x the stretch of its more stretched half between the grasped points (costs.half_stretch),
all candidates at once. Candidates predicted past ``stretch_reject_fraction`` of the permitted strain are
dropped; when every candidate is past it (the garment is already stretched or caught), only the
``relief_share`` that stretch it least remain, so the MPC eases the pull instead of holding.
"""
import time

import numpy as np

from garment_insertion_ros.control.context import BodyContextCache
from garment_insertion_ros.control.costs import COST_FUNCTIONS, grasped_indices, half_stretch
from garment_insertion_ros.control.guard import RULES, rule_violations
from garment_insertion_ros.control.interface import Controller, Decision, step_length
from garment_insertion_ros.control.sampling import sample_candidates

# Relative tightening of the guard limits in the filter, so rounding can never let the guard reject a pick.
FILTER_MARGIN = 1e-6


class MPCController(Controller):

    def __init__(self, task, config, predictor, cost='coverage', name='mpc'):
        section = config[name]
        super().__init__(task, section)
        self.horizon = int(section.get('horizon', 1))
        if self.horizon not in (1, 2):
            raise ValueError(f'{name}.horizon: 1 or 2 prediction steps are implemented (got {self.horizon})')
        self.branches = int(section.get('horizon_branches', 16))
        self.second_step_candidates = int(section.get('second_step_candidates', 64))
        if self.horizon == 2 and (self.branches < 1 or self.second_step_candidates < 1):
            raise ValueError(f'{name}: horizon_branches and second_step_candidates must be >= 1')
        self.name = name
        self.predictor = predictor
        self.cost_function = COST_FUNCTIONS[cost]
        self.n_candidates = int(section['n_candidates'])
        delta = step_length(task, section, config['guard'], name)
        self.delta = delta * task.scale
        self.weight = float(section['cost_weight'])
        self.bodies = BodyContextCache(task, config['guard'], section.get('cross_section_samples', 300))
        self.rng = np.random.default_rng()
        self.strain_gain = float(section.get('strain_gain', 0.0))
        fraction = float(section.get('stretch_reject_fraction', 0.0))
        self.relief_share = float(section.get('relief_share', 0.1))
        # Largest predicted half stretch a candidate may have (None: no stretch check for this task).
        self.stretch_limit = None
        if task.permitted_strain > 0 and fraction > 0:
            if not self.strain_gain > 0 or not 0 < self.relief_share <= 1:
                raise ValueError(f'{name}: the stretch check needs strain_gain > 0 and relief_share in (0, 1]')
            self.stretch_limit = fraction * float(task.permitted_strain) / self.strain_gain

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)

    def act(self, obs):
        timings = {}
        clock = time.perf_counter()

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            timings[stage] = (now - clock) * 1e3
            clock = now

        context = self.bodies.get(obs.body, obs.extra_clearance)
        candidates = sample_candidates(self.rng, obs.grippers, self.n_candidates, self.delta)
        lap('sampling_ms')
        safe, rejected = self.safe_mask(context, obs.grippers, candidates, obs.body)
        candidates = candidates[safe]
        lap('filtering_ms')
        info = {'n_candidates': self.n_candidates, 'n_safe': int(len(candidates)), 'rejected': rejected,
                'timings': timings}
        if len(candidates) == 0:
            return Decision(None, dict(info, reason='no safe candidate action (rejections per rule: '
                                             + ', '.join(f'{k} {v}' for k, v in rejected.items() if v) + ')'))
        predicted = np.asarray(self.predictor.predict(obs.opening, obs.body, obs.grippers, candidates))
        lap('prediction_ms')
        costs, total = self._costs(predicted, context)
        stretch = None
        if self.stretch_limit is not None:
            stretch = half_stretch(predicted, grasped_indices(obs.opening, obs.grippers), self.task.rest_radius,
                                   self.task.scale)
            allowed = self._stretch_allowed(stretch)
            info['n_overstretched'] = int(np.sum(~(stretch <= self.stretch_limit)))
            total = np.where(allowed, total, np.inf)
        lap('cost_ms')
        choice = total
        if self.horizon == 2:
            choice = self._two_step_costs(context, obs.body, candidates, predicted, total)
            info['lookahead_cost'] = float(np.min(choice))
            lap('lookahead_ms')
        best = int(np.argmin(choice))
        lap('argmin_ms')
        timings['total_ms'] = sum(timings.values())
        if not np.isfinite(total[best]):
            return Decision(None, dict(info, reason='no finite prediction for any safe candidate'))
        if stretch is not None:
            info['predicted_strain'] = float(self.strain_gain * stretch[best])
        return Decision(candidates[best].copy(), dict(
            info, cost=float(total[best]), progress_cost=float(costs.progress[best]),
            shape_cost=float(costs.shape[best]), predicted_opening=predicted[best]))

    def _stretch_allowed(self, stretch):
        """(B,) candidates within the stretch limit; when none is, the relief_share least stretching."""
        allowed = stretch <= self.stretch_limit
        if allowed.any():
            return allowed
        finite = np.isfinite(stretch)
        if not finite.any():
            return allowed
        return finite & (stretch <= np.quantile(stretch[finite], self.relief_share))

    def safe_mask(self, context, grippers, candidates, body):
        """Mask of the candidates that pass every guard rule, and the rejection count per rule."""
        violations = rule_violations(context.limits.tightened(FILTER_MARGIN), grippers, candidates, body)
        safe = ~np.logical_or.reduce([violations[rule] for rule in RULES])
        return safe, {rule: int(violations[rule].sum()) for rule in RULES}

    def _costs(self, predicted, context):
        """Cost breakdown and total per prediction; a non-finite prediction costs inf."""
        costs = self.cost_function(predicted, context.cross_section, self.task.target_depth, self.weight,
                                   self.task.scale)
        return costs, np.where(np.all(np.isfinite(predicted), axis=(1, 2)), costs.total, np.inf)

    def _two_step_costs(self, context, body, firsts, predicted, first_costs):
        """(len(firsts),) cost after the best safe second step of each of the cheapest first steps; inf for
        the other first steps. A branch without a safe or finite second step keeps its one-step cost, so
        horizon 2 never holds where horizon 1 would move."""
        values = np.full(len(firsts), np.inf)
        for i in np.argsort(first_costs)[:self.branches]:
            if not np.isfinite(first_costs[i]):
                continue
            seconds = sample_candidates(self.rng, firsts[i], self.second_step_candidates, self.delta)
            seconds = seconds[self.safe_mask(context, firsts[i], seconds, body)[0]]
            if len(seconds):
                after = np.asarray(self.predictor.predict(predicted[i], body, firsts[i], seconds))
                values[i] = np.min(self._costs(after, context)[1])
            if not np.isfinite(values[i]):
                values[i] = first_costs[i]
        return values
