"""One-step random-shooting MPC of Sec. VI (eq. 8), with the coverage cost (the paper's method) or the
centroid cost (the Sec. VII-B baseline).

Per decision: sample N candidate actions of fixed step delta -> drop those that break a guard rule
(clearance to the body, workspace, step, gripper distance) -> one batched call of the dynamics model for
the survivors -> cost of every predicted opening -> argmin. Holds (targets None) when no candidate is safe
or no prediction is finite. Horizon 1 only: the paper found longer horizons no better and much slower,
and the predictor contract takes one current opening, so a longer horizon would cost B model calls.
"""
import time

import numpy as np

from garment_insertion_ros.control.context import BodyContextCache
from garment_insertion_ros.control.costs import COST_FUNCTIONS
from garment_insertion_ros.control.guard import RULES, rule_violations
from garment_insertion_ros.control.interface import Controller, Decision, step_length
from garment_insertion_ros.control.sampling import sample_candidates

# Relative tightening of the guard limits in the filter, so rounding can never let the guard reject a pick.
FILTER_MARGIN = 1e-6


class MPCController(Controller):

    def __init__(self, task, config, predictor, cost='coverage', name='mpc'):
        section = config[name]
        super().__init__(task, section)
        if int(section.get('horizon', 1)) != 1:
            raise ValueError(f'{name}.horizon: only a one-step horizon is implemented (got {section["horizon"]})')
        self.name = name
        self.predictor = predictor
        self.cost_function = COST_FUNCTIONS[cost]
        self.n_candidates = int(section['n_candidates'])
        delta = step_length(task, section, config['guard'], name)
        self.delta = delta * task.scale
        self.weight = float(section['cost_weight'])
        self.bodies = BodyContextCache(task, config['guard'], section.get('cross_section_samples', 300))
        self.rng = np.random.default_rng()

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

        context = self.bodies.get(obs.body)
        candidates = sample_candidates(self.rng, obs.grippers, self.n_candidates, self.delta)
        lap('sampling_ms')
        violations = rule_violations(context.limits.tightened(FILTER_MARGIN), obs.grippers, candidates, obs.body)
        safe = ~np.logical_or.reduce([violations[rule] for rule in RULES])
        rejected = {rule: int(violations[rule].sum()) for rule in RULES}
        candidates = candidates[safe]
        lap('filtering_ms')
        info = {'n_candidates': self.n_candidates, 'n_safe': int(len(candidates)), 'rejected': rejected,
                'timings': timings}
        if len(candidates) == 0:
            return Decision(None, dict(info, reason='no safe candidate action (rejections per rule: '
                                             + ', '.join(f'{k} {v}' for k, v in rejected.items() if v) + ')'))
        predicted = np.asarray(self.predictor.predict(obs.opening, obs.body, obs.grippers, candidates))
        lap('prediction_ms')
        costs = self.cost_function(predicted, context.cross_section, self.task.target_depth, self.weight,
                                   self.task.scale)
        total = np.where(np.all(np.isfinite(predicted), axis=(1, 2)), costs.total, np.inf)
        lap('cost_ms')
        best = int(np.argmin(total))
        lap('argmin_ms')
        timings['total_ms'] = sum(timings.values())
        if not np.isfinite(total[best]):
            return Decision(None, dict(info, reason='no finite prediction for any safe candidate'))
        return Decision(candidates[best].copy(), dict(
            info, cost=float(total[best]), progress_cost=float(costs.progress[best]),
            shape_cost=float(costs.shape[best]), predicted_opening=predicted[best]))
