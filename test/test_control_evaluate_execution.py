"""evaluate-control --execution arms: the trials' moves go through the fake robot's arms (robot/robot_env.py),
as fake_robot_node executes them, and the rows and the table say so."""
import os

import pytest

from garment_insertion_ros.control import evaluate as evaluation
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.robot.robot_env import robot_env_for
from garment_insertion_ros.sim.scene import load_scene

SCENARIO = 'jacket_hand'


def test_arms_execution_moves_through_the_fake_robot(tmp_path):
    config = load_control_config(overrides={'mpc': {'n_candidates': 64}})
    rows, summary, _ = evaluation.evaluate([(SCENARIO, SCENARIO)], ['mpc'], 1, seed=0, config=config,
                                           execution='arms', out_dir=str(tmp_path), stream=open(os.devnull, 'w'))
    robot = evaluation._WORKER['envs'][(SCENARIO, 'arms')][1].robot
    assert rows[0]['execution'] == 'arms' and summary[0]['execution'] == 'arms'
    assert rows[0]['moves'] > 0 and robot.commands_accepted == rows[0]['moves']
    assert "fake robot's arms" in (tmp_path / 'results.md').read_text()


def test_an_unknown_execution_is_refused():
    with pytest.raises(ValueError, match='execution must be one of'):
        evaluation._new_env(load_scene(SCENARIO), 'teleported')


def test_waiting_lets_robot_time_pass_with_the_arms_still():
    env = robot_env_for(load_scene(SCENARIO))
    try:
        env.reset(0)
        before_time, before_joints = env.robot.robot_time, env.robot.joints.copy()
        env.wait(0.1)
        assert env.robot.robot_time == pytest.approx(before_time + 0.1)
        assert (env.robot.joints == before_joints).all()
    finally:
        env.close()
