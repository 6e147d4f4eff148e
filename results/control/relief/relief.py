"""Tension-aware relief probe: when the last move's peak garment strain passed THETA of the limit (a wrist
force reading's stand-in), the next move goes back where the grippers were, and the decision after it drops
candidates along the move that caught."""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate, episode, mpc
from garment_insertion_ros.control.interface import Decision
scenario, trials, seed, theta = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
cos_max = float(sys.argv[5]) if len(sys.argv) > 5 else 0.5
STATE = {}
_run = episode.run_episode
def run(env, controller, task, config, seed, record=False, **k):
    STATE.clear(); STATE['env'] = env; STATE['lim'] = float(env.scene.sim.strain_limit)
    mg = env.move_grippers
    def move(targets):
        before = np.asarray(env.gripper_positions(), float).copy()
        r = mg(targets)
        STATE['last'] = (before, np.asarray(targets, float).copy(), float(getattr(r, 'max_strain', 0.0)))
        return r
    env.move_grippers = move
    r = _run(env, controller, task, config, seed, record=True, **k)
    print('RESULT', r.success, r.failure, 'reliefs', STATE.get('reliefs', 0), ' '.join(f'{s / STATE["lim"]:.2f}' for s in r.strains), flush=True)
    return r
episode.run_episode = run
_act = mpc.MPCController.act
_safe = mpc.MPCController.safe_mask
def safe_mask(self, context, grippers, candidates, body):
    safe, rej = _safe(self, context, grippers, candidates, body)
    tabu = STATE.get('tabu')
    if tabu is not None:
        d = (np.asarray(candidates) - np.asarray(grippers)[None]).reshape(len(candidates), -1)
        cos = d @ tabu / np.maximum(np.linalg.norm(d, axis=1) * np.linalg.norm(tabu), 1e-12)
        safe = safe & (cos < cos_max)
    return safe, rej
mpc.MPCController.safe_mask = safe_mask
def act(self, obs):
    last = STATE.get('last')
    if last is not None and last[2] > theta * STATE['lim'] and not STATE.get('relieved'):
        before, targets, strain = last
        STATE['relieved'] = True
        STATE['tabu'] = (targets - before).ravel()
        STATE['reliefs'] = STATE.get('reliefs', 0) + 1
        return Decision(before.copy(), {'reason': 'relief'})
    STATE['relieved'] = False
    d = _act(self, obs)
    STATE['tabu'] = None
    return d
mpc.MPCController.act = act
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, json_path=None)
