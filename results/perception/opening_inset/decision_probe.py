"""Per decision of one perception-in-the-loop trial: the success rule on what the planner sees (coverage,
depth quantile) next to the same rule on the simulator's ground truth, and the cloth's largest strain
(results/perception/README.md, "an inset for a perceived opening").

    CONFIG=control.yaml .venv/bin/python results/perception/opening_inset/decision_probe.py SCENARIO SEED ...

A SEED is an environment seed (the demo's --seed) or BASE:TRIAL (trial TRIAL of evaluate-control --seed
BASE). Depths are printed in opening radii. One process (the patches do not reach spawned workers).
"""
import os
import sys

from garment_insertion_ros.control import episode, evaluate
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.success import SuccessRule
from garment_insertion_ros.perception import sim_observer


def env_seed(argument, scenario):
    if ':' in argument:
        base, trial = argument.split(':')
        return evaluate.trial_seed(int(base), scenario, int(trial))
    return int(argument)


scenario = sys.argv[1]
seeds = [env_seed(a, scenario) for a in sys.argv[2:]]
ENV = [None]
_call = sim_observer.SimObserver.__call__


def _call_keeping_env(self, env):
    ENV[0] = env
    return _call(self, env)


sim_observer.SimObserver.__call__ = _call_keeping_env
_next_step = episode.EpisodeRules.next_step


def _next_step_logged(self, obs, state=None, now_s=0.0):
    step = _next_step(self, obs, state, now_s)
    env = ENV[0]
    if env is not None:
        truth = SuccessRule(self.task, env.body_points(), self.success_section).assess(env.opening_points())
        seen = step.assessment or self.assess(obs.opening, state)
        print(f'  decision {self.decisions:2d} {step.kind:6s} seen: coverage {seen.coverage:.3f} depth quantile '
              f'{seen.depth_quantile:.3f} | truth: coverage {truth.coverage:.3f} depth quantile '
              f'{truth.depth_quantile:.3f}{" SUCCESS" if truth.success else ""} | strain {env.world.max_strain():.3f}',
              flush=True)
    return step


episode.EpisodeRules.next_step = _next_step_logged
config = load_control_config(os.environ.get('CONFIG') or None)
for seed in seeds:
    spec = evaluate.TrialSpec(scenario, scenario, 'mpc', 0, seed, None, config, False, observation='perception')
    row = evaluate.run_trial(spec)
    print(f'{scenario} seed {seed}: success {row["success"]} failure {row["failure"]} steps {row["steps"]} '
          f'coverage {row["coverage"]:.3f} | {row["detail"]}', flush=True)
