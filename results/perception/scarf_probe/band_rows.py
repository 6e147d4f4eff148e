"""The scarf with perception in the loop: per frame, the garment points the ring centre line is made of, the
simulator's cloth grid and the perceived opening, in the camera frame, pickled for band_rows_table.py:

    .venv/bin/python results/perception/scarf_probe/band_rows.py TRIALS
"""
import sys, pickle
import numpy as np
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.perception import opening as opening_mod
from garment_insertion_ros.perception.sim_observer import SimObserver
from garment_insertion_ros.perception.geometry import transform_points

RECORDS = []
CURRENT = {}
orig_ring = opening_mod.ring_centre_line
orig_angular = opening_mod.angular_bin_medians

def angular(points, bins):
    CURRENT['visible'] = np.array(points)
    return orig_angular(points, bins)
opening_mod.angular_bin_medians = angular

class Obs(SimObserver):
    def _observe(self, env):
        CURRENT.clear()
        import garment_insertion_ros.perception.sim_observer as so
        orig_render = so.render_realistic
        def render(*a, **k):
            f = orig_render(*a, **k); CURRENT['frame'] = f; return f
        so.render_realistic = render
        try:
            out = super()._observe(env)
        finally:
            so.render_realistic = orig_render
        if 'visible' in CURRENT and out[0] is not None:
            f = CURRENT['frame']; s = env.scene.scale
            cam_T_world = np.linalg.inv(f.world_T_camera)
            grid = transform_points(env.node_positions() * s, cam_T_world)
            perceived = transform_points(np.asarray(out[0].opening) * s, cam_T_world)
            RECORDS.append(dict(visible=CURRENT['visible'], grid=grid, perceived=perceived,
                                step=self.observations, gi=list(env.gripper_indices),
                                grippers=transform_points(np.asarray(out[0].grippers) * s, cam_T_world)))
        return out

evaluate.observer_for = lambda observation, seed, max_lost_frames: Obs(seed=seed, max_lost_frames=max_lost_frames)
trials = int(sys.argv[1]) if len(sys.argv) > 1 else 2
evaluate.evaluate(evaluate.resolve_scenarios('scarf_head'), ['mpc'], trials, 0, observations=('perception',), json_path=None)
pickle.dump(RECORDS, open('/tmp/scarf_band_rows.pkl', 'wb'))
print('records', len(RECORDS))
