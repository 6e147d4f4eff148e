"""Offline evaluation with every move executed by the fake robot's arms (robot/robot_env.py, as
fake_robot_node executes it): robot_probe.py OBSERVATION SCENARIO TRIALS [SEED] [CANDIDATES]"""
import sys
from garment_insertion_ros.control import evaluate
from garment_insertion_ros.robot.fake_robot import FakeRobot
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.robot_env import RobotEnv
from garment_insertion_ros.robot.sim_adapter import open_scene

obs_kind, scenario, trials = sys.argv[1], sys.argv[2], int(sys.argv[3])
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
config = None
if len(sys.argv) > 5:
    from garment_insertion_ros.control.config import load_control_config
    config = load_control_config(overrides={'mpc': {'n_candidates': int(sys.argv[5])}})

def _env_for(scene_ref):
    if scene_ref not in evaluate._WORKER['envs']:
        env, scene, monitor = open_scene(scene_ref)
        robot = FakeRobot(env, scene_frame_for(scene), task_monitor_factory=monitor)
        evaluate._WORKER['envs'][scene_ref] = (scene, RobotEnv(robot))
    return evaluate._WORKER['envs'][scene_ref]

evaluate._env_for = _env_for
evaluate.evaluate(evaluate.resolve_scenarios(scenario), ['mpc'], trials, seed, config=config,
                  observations=(obs_kind,), json_path=None)
