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

Optional, off by default (measured on the sleeve, results/control/README.md): ``margin_weight`` adds
w_t x C_tight (costs.tightness_cost: how closely the projected opening sits around the cross-section's
outline, within ``margin``); ``optimiser: cem`` spends the same ``n_candidates`` over ``cem_rounds``
rounds of the cross-entropy method, each later round drawn around the ``cem_elite`` share of the cheapest
candidates so far (one batched prediction per round), and takes the cheapest of all.
"""
import time

import numpy as np

from garment_insertion_ros.control.context import BodyContextCache
from garment_insertion_ros.control.costs import COST_FUNCTIONS, grasped_indices, half_stretch, tightness_cost
from garment_insertion_ros.control.guard import RULES, rule_violations
from garment_insertion_ros.control.interface import Controller, Decision, step_length
from garment_insertion_ros.control.sampling import gaussian_candidates, sample_candidates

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
        self.margin_weight = float(section.get('margin_weight', 0.0))
        self.margin = float(section.get('margin', 0.3))
        if self.margin_weight > 0 and not self.margin > 0:
            raise ValueError(f'{name}.margin must be > 0 with a margin_weight')
        self.optimiser = str(section.get('optimiser', 'random'))
        self.cem_rounds = int(section.get('cem_rounds', 3))
        self.cem_elite = float(section.get('cem_elite', 0.1))
        self.cem_min_std = float(section.get('cem_min_std', 0.1))
        if self.optimiser not in ('random', 'cem'):
            raise ValueError(f'{name}.optimiser: random or cem (got {self.optimiser!r})')
        if self.optimiser == 'cem' and not (self.cem_rounds >= 2 and self.n_candidates >= 2 * self.cem_rounds
                                            and 0 < self.cem_elite <= 1):
            raise ValueError(f'{name}: cem needs cem_rounds >= 2, n_candidates >= 2 x cem_rounds and cem_elite in (0, 1]')

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)

    def act(self, obs):
        timings = {}
        clock = time.perf_counter()

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            timings[stage] = timings.get(stage, 0.0) + (now - clock) * 1e3   # summed over CEM rounds
            clock = now

        context = self.bodies.get(obs.body, obs.extra_clearance, obs.sample_gap)
        info = {'n_candidates': self.n_candidates, 'timings': timings}
        grasped = None
        if self.stretch_limit is not None:
            grasped = grasped_indices(obs.opening, obs.grippers)
            observed = half_stretch(obs.opening, grasped, self.task.rest_radius, self.task.scale)[0]
            info['observed_strain'] = float(self.strain_gain * observed)
        batches, rejected = [], {rule: 0 for rule in RULES}
        for round_size in self._round_sizes():
            candidates = (sample_candidates(self.rng, obs.grippers, round_size, self.delta) if not batches else
                          self._refit_candidates(obs.grippers, batches, round_size))
            lap('sampling_ms')
            safe, round_rejected = self.safe_mask(context, obs.grippers, candidates, obs.body)
            rejected = {rule: rejected[rule] + round_rejected[rule] for rule in RULES}
            candidates = candidates[safe]
            lap('filtering_ms')
            if len(candidates) == 0:
                if batches:
                    continue
                break
            predicted = np.asarray(self.predictor.predict(obs.opening, obs.body, obs.grippers, candidates))
            lap('prediction_ms')
            costs, total = self._costs(predicted, context)
            stretch = None
            if grasped is not None:
                stretch = half_stretch(predicted, grasped, self.task.rest_radius, self.task.scale)
            batches.append(dict(candidates=candidates, predicted=predicted, costs=costs, total=total,
                                stretch=stretch))
            lap('cost_ms')
        info.update(rejected=rejected, n_safe=int(sum(len(b['candidates']) for b in batches)))
        if not batches:
            return Decision(None, dict(info, reason='no safe candidate action (rejections per rule: '
                                             + ', '.join(f'{k} {v}' for k, v in rejected.items() if v) + ')'))
        candidates, predicted, total, stretch, costs = self._merged(batches)
        if stretch is not None:
            info['n_overstretched'] = int(np.sum(~(stretch <= self.stretch_limit)))
            total = np.where(self._stretch_allowed(stretch), total, np.inf)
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

    def _round_sizes(self):
        """Candidates per sampling round: all at once (random shooting) or split over the CEM rounds."""
        if self.optimiser == 'random':
            return [self.n_candidates]
        share = self.n_candidates // self.cem_rounds
        return [self.n_candidates - share * (self.cem_rounds - 1)] + [share] * (self.cem_rounds - 1)

    def _refit_candidates(self, grippers, batches, count):
        """CEM: candidates drawn around the elite (cheapest) of everything evaluated so far."""
        candidates, _, total, stretch, _ = self._merged(batches)
        if stretch is not None:
            total = np.where(self._stretch_allowed(stretch), total, np.inf)
        finite = np.flatnonzero(np.isfinite(total))
        if len(finite) == 0:
            return sample_candidates(self.rng, grippers, count, self.delta)
        elite = finite[np.argsort(total[finite])[:max(2, int(np.ceil(self.cem_elite * len(finite))))]]
        directions = (candidates[elite] - np.asarray(grippers, dtype=np.float64)[None]) / self.delta
        return gaussian_candidates(self.rng, grippers, count, self.delta, directions.mean(axis=0),
                                   directions.std(axis=0) + self.cem_min_std)

    @staticmethod
    def _merged(batches):
        """The batches of all rounds as one: candidates, predictions, totals, stretches, cost breakdown."""
        def join(key):
            return np.concatenate([b[key] for b in batches])
        stretch = join('stretch') if batches[0]['stretch'] is not None else None
        costs = batches[0]['costs']
        if len(batches) > 1:
            costs = type(costs)(*(np.concatenate([getattr(b['costs'], f) for b in batches])
                                  for f in ('total', 'progress', 'shape')))
        return join('candidates'), join('predicted'), join('total'), stretch, costs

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
        total = costs.total
        if self.margin_weight > 0:
            total = total + self.margin_weight * tightness_cost(predicted, context.cross_section, self.margin,
                                                                self.task.scale)
        return costs, np.where(np.all(np.isfinite(predicted), axis=(1, 2)), total, np.inf)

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
