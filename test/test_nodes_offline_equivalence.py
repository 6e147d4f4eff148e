"""One episode logic: the same seeded trial offline (control/episode.run_episode on the fake robot's arms,
robot/robot_env.py) and through the nodes (fake_robot_node and mpc_node over DDS, lock-step, ground-truth
clouds) ends with the same outcome after the same number of decisions and commands."""
import json

import numpy as np

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.episode import run_episode
from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.predictors import load_predictor
from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor
from garment_insertion_ros.robot.fake_robot import FakeRobot
from garment_insertion_ros.robot.frames import scene_frame_for
from garment_insertion_ros.robot.robot_env import RobotEnv
from garment_insertion_ros.robot.sim_adapter import open_scene
from helpers.polling import wait_until
from node_fixtures import start_node

SCENARIO, SEED, CANDIDATES = 'jacket_hand', 0, 128


def _offline():
    env, scene, monitor = open_scene(SCENARIO)
    robot = FakeRobot(env, scene_frame_for(scene), task_monitor_factory=monitor)
    config = load_control_config(overrides={'mpc': {'n_candidates': CANDIDATES}})
    task = task_from_scene(scene, SCENARIO)
    controller = make_controller('mpc', task, config, load_predictor(None))
    try:
        return run_episode(RobotEnv(robot), controller, task, config, SEED, record=True), robot.frame
    finally:
        robot.close()


def test_the_same_trial_offline_and_through_the_nodes_ends_alike(processes, ros_node):
    offline, frame = _offline()
    node = ros_node('equivalence_check')
    monitor = EpisodeMonitor(node, body_topic='/sim/body_points', body_latched=False)
    start_node(processes, 'mpc_node', {'scenario': SCENARIO, 'controller': 'mpc', 'dynamics': 'in_process',
                                       'observation_source': 'ground_truth', 'n_candidates': CANDIDATES,
                                       'seed': SEED})
    # The planner cannot move before the robot exists: the monitor hears it first, so that no target is
    # published before the monitor's subscription is matched (DDS discovery can take seconds here).
    wait_until(lambda: monitor.state() and node.count_publishers('/bimanual_target') >= 1, 120,
               message='the planner status and its target publisher at the monitor')
    start_node(processes, 'fake_robot_node', {'scene': SCENARIO, 'seed': SEED})
    wait_until(lambda: monitor.state().get('state') == 'done', 240, interval_s=0.2,
               message=f'the end of the episode through the nodes (planner {monitor.state()})')
    status = monitor.state()
    # Every target the planner published is where the offline trial's arms went next (within the IK tolerance).
    node_targets = [frame.points_to_sim(r.targets) for r in monitor.targets_since(0.0)]
    gaps = [float(np.abs(done - target).max()) for done, target in zip(offline.grippers[1:], node_targets)]
    print(f"\n[equivalence] offline: {'success' if offline.success else offline.failure} after "
          f'{offline.steps} decisions, {offline.moves} moves; nodes: {status["result"]} after '
          f'{status["decisions"]} decisions, {status["step"]} targets; targets within '
          f'{max(gaps) * frame.scale * 1e3:.3f} mm of the offline moves')
    assert status['result'] == ('success' if offline.success else offline.failure), (status, offline.detail)
    assert status['decisions'] == offline.steps and status['step'] == offline.moves, json.dumps(status)
    assert len(node_targets) == offline.moves, f'the monitor saw {len(node_targets)} of {offline.moves} targets'
    assert max(gaps) < 0.002 / frame.scale, f'targets apart by up to {max(gaps) * frame.scale * 1e3:.2f} mm: {gaps}'

