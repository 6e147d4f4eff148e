"""One trial of the MPC on a moving body (the simulator's ground truth), every step printed: what the episode
rules did (decide, wait or follow), the cloth's largest strain, the grippers' span and the body's speed.

    .venv/bin/python results/motion/follow/trace.py sleeve_hand nod 1 1.5     # scene, profile, trial, follow_max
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
scenario, profile, trial, follow = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
scene = load_scene(scenario); task = evaluate.task_from_scene(scene, scenario)
env = InsertionEnv(scene); env.set_motion(MotionSpec(profile=profile))
orig = episode.EpisodeRules.next_step
def next_step(self, obs, state=None, now_s=0.0):
    step = orig(self, obs, state, now_s)
    g = env.gripper_positions()
    print(f't {now_s:6.2f} {("follow" if step.follow else step.kind):6s} strain {env.world.max_strain():.3f} span {np.linalg.norm(g[1]-g[0]):.2f} speed {state.max_speed(obs.body) if state else 0:.2f} {step.reason[-110:]}', flush=True)
    return step
episode.EpisodeRules.next_step = next_step
config = load_control_config(overrides={'motion': {'follow_max': follow}})
controller = make_controller('mpc', task, config, load_predictor(None))
r = episode.run_episode(env, controller, task, config, evaluate.trial_seed(0, scenario, trial))
print(r.success, r.failure, r.detail[:200])
