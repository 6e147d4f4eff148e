"""Per trial: the largest cloth strain seen at hold steps (waits and follow moves) and before planned moves,
with the grippers following the body (follow_max 1.5) and held still (follow_max 0).

    .venv/bin/python results/motion/follow/hold_strain.py sleeve_hand nod 0,1,2
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate, episode
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.predictors import load_predictor
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene
from garment_insertion_ros.sim.body_motion import MotionSpec
scenario, profile, trials = sys.argv[1], sys.argv[2], [int(t) for t in sys.argv[3].split(',')]
predictor = load_predictor(None)
scene = load_scene(scenario); task = evaluate.task_from_scene(scene, scenario)
env = InsertionEnv(scene); env.set_motion(MotionSpec(profile=profile))
orig = episode.EpisodeRules.next_step
LOG = []
def next_step(self, obs, state=None, now_s=0.0):
    step = orig(self, obs, state, now_s)
    LOG.append((step.kind if not step.follow else 'follow', float(env.world.max_strain()) if env.world else np.nan))
    return step
episode.EpisodeRules.next_step = next_step
for trial in trials:
    for follow in (0.0, 1.5):
        config = load_control_config(overrides={'motion': {'follow_max': follow}})
        LOG.clear()
        controller = make_controller('mpc', task, config, predictor)
        r = episode.run_episode(env, controller, task, config, evaluate.trial_seed(0, scenario, trial))
        hold = max([s for k, s in LOG if k in ('wait', 'follow')], default=np.nan)
        plan = max([s for k, s in LOG if k == 'decide'], default=np.nan)
        print(f'{scenario} {profile} trial {trial} follow_max {follow}: {"success" if r.success else r.failure} in {r.steps}, '
              f'follows {r.follows}, max strain at holds {hold:.3f}, before planned moves {plan:.3f}, while moved {r.max_strain_while_body_moved or 0:.3f} (limit {scene.sim.strain_limit})', flush=True)
