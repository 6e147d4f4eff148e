"""Where a perceived success the ground truth does not confirm comes from (results/perception/README.md,
"the body cloud's sample gap composed at right angles"): at every success the planner sees, the success
rule's coverage of four pairings: the perceived opening on the perceived body's cross-section (what the
planner judged), the true opening on the true body's (the ground truth), and the two crossed.

    .venv/bin/python results/perception/sample_gap/success_probe.py SCENARIO TRIALS SEED

One process (the patches do not reach spawned workers); one line per perceived success.
"""
import sys

import numpy as np

from garment_insertion_ros.control import episode, evaluate
from garment_insertion_ros.control.success import SuccessRule
from garment_insertion_ros.perception import sim_observer

scenario, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ENV = [None]
_call = sim_observer.SimObserver.__call__


def _call_keeping_env(self, env):
    ENV[0] = env
    return _call(self, env)


sim_observer.SimObserver.__call__ = _call_keeping_env
_next_step = episode.EpisodeRules.next_step


def _next_step_logged(self, obs, state=None, now_s=0.0):
    step = _next_step(self, obs, state, now_s)
    if step.kind == 'end' and step.failure == '' and ENV[0] is not None:
        env, section = ENV[0], self.success_section
        true_rule = SuccessRule(self.task, env.body_points(), section)
        perceived_rule = SuccessRule(self.task, self.captured_body, section)
        true_opening = env.opening_points()
        rows = {'perceived/perceived': perceived_rule.assess(obs.opening),
                'true/true': true_rule.assess(true_opening),
                'perceived opening/true body': true_rule.assess(obs.opening),
                'true opening/perceived body': perceived_rule.assess(true_opening)}
        areas = {name: rule.cross_section.samples.shape[0] for name, rule in
                 (('true', true_rule), ('perceived', perceived_rule))}
        print('SUCCESS SEEN:', '; '.join(f'{k} coverage {a.coverage:.3f} depth_q {a.depth_quantile:.3f}'
                                        for k, a in rows.items()),
              '| cross-section samples', areas,
              '| opening distance to truth mm (median)',
              round(float(np.median(np.linalg.norm(obs.opening[:, None] - true_opening[None], axis=2).min(1)))
                    * env.scene.scale * 1000, 1), flush=True)
    return step


episode.EpisodeRules.next_step = _next_step_logged
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, observations=('perception',),
                  workers=1)
