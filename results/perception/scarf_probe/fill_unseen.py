"""The scarf with perception in the loop, the perceived opening's points with no garment pixel within
SUPPORT_M (default 8 mm) replaced (results/perception/README.md, "what was tried on the perceived scarf ring"):

    .venv/bin/python results/perception/scarf_probe/fill_unseen.py fuse_truth|fuse_pred scarf_head TRIALS [SUPPORT_M]

fuse_truth: by the simulator's ring at the same index (resampled between the grasps); fuse_pred: by the MPC's
prediction for the move it executed before this frame. The grasped points are kept.
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control import mpc as mpc_mod
from garment_insertion_ros.control.interface import Observation
from garment_insertion_ros.perception import pipeline as pipe_mod
from garment_insertion_ros.perception.sim_observer import SimObserver
from garment_insertion_ros.perception.geometry import back_project, transform_points
from garment_insertion_ros.perception.inputs import valid_depth_mask
from garment_insertion_ros.perception.ordering import resample_between_anchors

mode, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
SUPPORT_M = float(sys.argv[4]) if len(sys.argv) > 4 else 0.008
LAST = {}
REPLACED = []

orig_extract = pipe_mod.extract_opening
def extract(depth, mask, intrinsics, *a, **k):
    rows, cols = np.nonzero(mask & valid_depth_mask(depth))
    LAST['garment'] = back_project(cols, rows, depth[rows, cols].astype(np.float64), intrinsics)
    return orig_extract(depth, mask, intrinsics, *a, **k)
pipe_mod.extract_opening = extract

orig_act = mpc_mod.MPCController.act
def act(self, obs):
    decision = orig_act(self, obs)
    LAST['predicted'] = decision.info.get('predicted_opening')
    return decision
mpc_mod.MPCController.act = act

class Fuse(SimObserver):
    def _start(self, env):
        super()._start(env); LAST.pop('predicted', None)
    def _observe(self, env):
        LAST.pop('garment', None)
        obs, refusal = super()._observe(env)
        if obs is None or 'garment' not in LAST:
            return obs, refusal
        s = env.scene.scale
        opening = np.array(obs.opening)
        # camera frame of this frame = inverse of world_T_camera: recompute from the garment cloud via the last frame
        world = transform_points(LAST['garment'], self._world_T_camera) / s
        d = np.linalg.norm(opening[:, None] - world[None], axis=2).min(1) * s
        unsupported = d > SUPPORT_M
        replacement = None
        if mode == 'fuse_truth':
            truth = env.opening_points()
            replacement = resample_between_anchors(truth, len(truth), env.gripper_indices, obs.grippers)
        elif LAST.get('predicted') is not None:
            replacement = np.asarray(LAST['predicted'], float)
        if replacement is not None and unsupported.any():
            unsupported[list(env.gripper_indices)] = False
            opening[unsupported] = replacement[unsupported]
            REPLACED.append(int(unsupported.sum()))
        return Observation(opening, obs.body, obs.grippers, extra_clearance=obs.extra_clearance), None

import garment_insertion_ros.perception.sim_observer as so
orig_render = so.render_realistic
def render(env, *a, **k):
    frame = orig_render(env, *a, **k)
    for inst in INSTANCES: inst._world_T_camera = frame.world_T_camera
    return frame
so.render_realistic = render
INSTANCES = []
def make(seed, max_lost_frames):
    o = Fuse(seed=seed, max_lost_frames=max_lost_frames); INSTANCES.append(o); return o
evaluate.observer_for = lambda observation, seed, max_lost_frames: make(seed, max_lost_frames)
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, 0, observations=('perception',), json_path=None)
print('replaced per observation: mean', np.mean(REPLACED) if REPLACED else 0, 'observations with any', len(REPLACED))
