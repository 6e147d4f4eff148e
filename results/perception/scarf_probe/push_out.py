"""The scarf with perception in the loop, the perceived opening's points that lie inside the body pushed out
to its surface (results/perception/README.md, "what was tried on the perceived scarf ring"):

    .venv/bin/python results/perception/scarf_probe/push_out.py push_true|push_perceived scarf_head TRIALS

push_true: the simulator's body points; push_perceived: the captured body cloud. Inside = nearer the task axis
than the farthest body point within 0.06 radii of height and 20 degrees of angle.
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.perception.sim_observer import SimObserver

mode, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
MOVED = []

def push_out(opening, body, origin, direction, dh=0.06, dtheta=np.radians(20), clearance=0.0):
    d = direction / np.linalg.norm(direction)
    def cyl(p):
        rel = p - origin
        h = rel @ d
        radial = rel - np.outer(h, d)
        return h, radial
    hb, rb = cyl(body)
    hp, rp = cyl(opening)
    # angles in the plane orthogonal to d
    e1 = np.cross(d, [1.0, 0, 0]); e1 = e1 if np.linalg.norm(e1) > 0.1 else np.cross(d, [0, 1.0, 0]); e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    ab = np.arctan2(rb @ e2, rb @ e1); ap = np.arctan2(rp @ e2, rp @ e1)
    nb = np.linalg.norm(rb, axis=1); npnt = np.linalg.norm(rp, axis=1)
    out = opening.copy(); moved = 0
    for i in range(len(opening)):
        near = (np.abs(hb - hp[i]) < dh) & (np.abs(np.angle(np.exp(1j * (ab - ap[i])))) < dtheta)
        if not near.any():
            continue
        surface = nb[near].max() + clearance
        if npnt[i] < surface:
            out[i] = opening[i] + rp[i] / max(npnt[i], 1e-9) * (surface - npnt[i])
            moved += 1
    MOVED.append(moved)
    return out

class Push(SimObserver):
    def __call__(self, env):
        obs = super().__call__(env)
        t = env.scene.task
        body = env.body_points() if mode == 'push_true' else np.asarray(obs.body)
        opening = push_out(np.asarray(obs.opening), body, np.asarray(t.axis_origin, float), np.asarray(t.axis_direction, float))
        return Observation(opening, obs.body, obs.grippers, extra_clearance=obs.extra_clearance)

original = evaluate.observer_for
evaluate.observer_for = lambda observation, seed, max_lost_frames: Push(seed=seed, max_lost_frames=max_lost_frames)
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, 0, observations=('perception',), json_path=None)
print('moved per observation: mean', np.mean(MOVED), 'max', max(MOVED), 'of', len(MOVED))
