"""The scarf with perception in the loop, the body cloud's sampling gap composed with the rest of the
clearance geometrically instead of added (results/perception/README.md, "the body cloud's sampling gap").

    .venv/bin/python results/perception/sample_gap/probe.py MODE SCENARIO TRIALS SEED OUT_DIR

MODE: linear (the code of commit a075d6e as it is: clearance + surface error + gap + still, added) or hypot
(the same code patched: clearance sqrt((guard + surface + still)^2 + gap^2), gap = half the cloud's median
point spacing), as commit c053143 then built it in. Runs in one process (the patch does not reach spawned
workers).
"""
import sys

import numpy as np

from garment_insertion_ros.control import evaluate
from garment_insertion_ros.control import guard as guard_module
from garment_insertion_ros.perception import sim_observer

mode, scenario, trials, seed, out_dir = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
GAP = [0.0]     # the current capture's gap, cloud units
SEEN = []

if mode == 'hypot':
    import open3d as o3d
    _capture = sim_observer.SimObserver._capture

    def _capture_with_gap(self, env, frame, grippers_camera, camera_T_world, scale):
        _capture(self, env, frame, grippers_camera, camera_T_world, scale)
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(self.body, float)))
        GAP[0] = 0.5 * float(np.median(np.asarray(cloud.compute_nearest_neighbor_distance())))
    sim_observer.SimObserver._capture = _capture_with_gap

    _with_extra = guard_module.SafetyLimits.with_extra_clearance

    def _with_extra_hypot(self, extra):
        gap = min(GAP[0], float(extra))
        if extra <= 0 or gap <= 0:
            return _with_extra(self, extra)
        composed = float(np.hypot(self.clearance + extra - gap, gap)) - self.clearance
        SEEN.append((extra, composed))
        return _with_extra(self, composed)
    guard_module.SafetyLimits.with_extra_clearance = _with_extra_hypot
elif mode != 'linear':
    raise SystemExit(f'unknown mode {mode}')

evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, observations=('perception',),
                  out_dir=out_dir, workers=1)
if SEEN:
    a = np.array(SEEN)
    print(f'extra clearance (cloud units): added median {np.median(a[:, 0]):.4f}, composed {np.median(a[:, 1]):.4f}')
