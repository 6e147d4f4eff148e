import sys
import numpy as np
from garment_insertion_ros.control import evaluate, episode
scenario, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
_run = episode.run_episode
def run(env, controller, task, config, seed, record=False, **k):
    r = _run(env, controller, task, config, seed, record=True, **k)
    lim = float(env.scene.sim.strain_limit)
    print('STRAINS', r.success, r.failure, lim, ' '.join(f'{s / lim:.2f}' for s in r.strains), flush=True)
    return r
episode.run_episode = run
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, json_path=None)
