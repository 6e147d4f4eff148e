"""The demo's seeds offline: run_episode on the fake robot's arms (RobotEnv) with the demo's seed for the scene
and the controller, perception by SimObserver(seed) or ground truth: demo_seeds.py SCENARIO OBS SEED..."""
import sys, time
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.episode import run_episode
from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.predictors import load_predictor
from garment_insertion_ros.perception.sim_observer import SimObserver
from garment_insertion_ros.robot.fake_robot import FakeRobot
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.robot_env import RobotEnv
from garment_insertion_ros.robot.sim_adapter import open_scene
from garment_insertion_ros.control.episode import observe_ground_truth

scenario, obs_kind = sys.argv[1], sys.argv[2]
if obs_kind.startswith('perception_fake_render'):   # the fake robot's own camera frames, as perception_node gets them
    from garment_insertion_ros.perception import sim_observer as _so
    _so.render_realistic = lambda env, level, look, skin, rng, before_garment=False, camera_spec=None: env.render(
        rng, before_garment=before_garment, camera_spec=camera_spec)
config = load_control_config()
predictor = load_predictor(None)
for seed in map(int, sys.argv[3:]):
    env, scene, monitor = open_scene(scenario)
    robot = FakeRobot(env, scene_frame_for(scene), task_monitor_factory=monitor)
    task = task_from_scene(scene, scenario)
    controller = make_controller('mpc', task, config, predictor)
    observe = SimObserver(seed=seed, max_lost_frames=int(config['evaluation']['max_lost_frames'])) \
        if obs_kind.startswith('perception') else observe_ground_truth
    if 'log' in sys.argv[2]:
        import numpy as np
        inner = observe
        def observe(env, inner=inner):
            o = inner(env)
            t = env.opening_points(); q = np.asarray(o.opening)
            d = np.linalg.norm(q[:, None] - t[None], axis=2)
            print('ERR mean %.1f max %.1f mm (perceived->true), true->perceived max %.1f' % (
                d.min(1).mean() * scene.scale * 1e3, d.min(1).max() * scene.scale * 1e3, d.min(0).max() * scene.scale * 1e3), flush=True)
            return o
    start = time.time()
    try:
        r = run_episode(RobotEnv(robot), controller, task, config, seed, observe=observe)
        print(f'{scenario} seed {seed} {obs_kind}: {"success" if r.success else r.failure} after {r.steps} steps '
              f'(coverage {r.coverage:.2f}, {r.detail[:100]}) {time.time() - start:.0f} s', flush=True)
    except LookupError as lost:
        print(f'{scenario} seed {seed} {obs_kind}: perception_lost {lost}', flush=True)
    robot.close()
