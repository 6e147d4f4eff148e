"""One trial planned from perception, every move printed with each gripper's distance to the true body and to the
perceived cloud (mm) and the moves that count as robot-caused clearance violations.

    .venv/bin/python results/perception/body_capture/violations.py scarf_head 1319713862 mpc
"""
import sys
import numpy as np
from garment_insertion_ros.control import evaluate, episode
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.predictors import load_predictor
from garment_insertion_ros.sim.env import InsertionEnv
from garment_insertion_ros.sim.scene import load_scene

scenario, seed, controller_name = sys.argv[1], int(sys.argv[2]), sys.argv[3]
config = load_control_config()
scene = load_scene(scenario)
task = evaluate.task_from_scene(scene, scenario)
clear = float(config['guard']['clearance']) * task.scale
env = InsertionEnv(scene)
observer = evaluate.observer_for('perception', seed, int(config['evaluation']['max_lost_frames']))
last = {}
orig_call = type(observer).__call__
def call(self, env_):
    obs = orig_call(self, env_)
    last['obs'] = obs
    return obs
type(observer).__call__ = call
orig_move = InsertionEnv.move_grippers
def move(self, targets):
    before = self.gripper_positions(); body = self.body_points()
    out = orig_move(self, targets)
    after = self.gripper_positions()
    obs = last.get('obs')
    d_true = np.sqrt(((after[:, None] - body[None]) ** 2).sum(-1)).min(1)
    d_was = np.sqrt(((before[:, None] - body[None]) ** 2).sum(-1)).min(1)
    d_perc = np.sqrt(((after[:, None] - obs.body[None]) ** 2).sum(-1)).min(1) if obs is not None else [np.nan] * 2
    flag = (d_true < clear) & (d_true < d_was - 1e-9)
    depth = (after - task.axis_origin) @ task.axis_direction
    sc = scene.scale * 1e3
    print(f'move: grippers depth {np.round(depth * scene.scale * 1e3, 0)} mm, xy {np.round(after[:, :2] * sc, 0).tolist()}, '
          f'true dist {np.round(d_true * sc, 1)}, perceived dist {np.round(np.array(d_perc) * sc, 1)}, margin '
          f'{obs.extra_clearance * sc if obs is not None else 0:.1f}, {"VIOLATION" if flag.any() else ""}', flush=True)
    return out
InsertionEnv.move_grippers = move
predictor = load_predictor(None)
controller = make_controller(controller_name, task, config, predictor)
result = episode.run_episode(env, controller, task, config, seed, observe=observer)
print(result.success, result.failure, result.steps, result.robot_caused_clearance_violations, result.min_clearance * scene.scale * 1e3)
