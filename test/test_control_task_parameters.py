"""The planner's base-frame task of a scenario carries everything the scene's task says, as the closed-loop
evaluation's does (the ROS planner and evaluate-control must run the same task)."""
import numpy as np
import pytest
import yaml

from garment_insertion_ros.control.evaluate import task_from_scene
from garment_insertion_ros.control.task_parameters import scenario_task
from garment_insertion_ros.sim.scene import load_scene, resolve_scene_path


def test_scenario_task_keeps_the_scene_step_length_and_budget(tmp_path):
    values = yaml.safe_load(open(resolve_scene_path('gown_head')))
    values['task']['delta'] = 0.2
    values['task']['step_budget'] = 17
    path = tmp_path / 'gown_head.yaml'
    path.write_text(yaml.safe_dump(values))
    base_task, sim_task = scenario_task(str(path)), task_from_scene(load_scene(str(path)), 'gown_head')
    assert base_task.delta == sim_task.delta == pytest.approx(0.2)     # normalised in both
    assert base_task.step_budget == sim_task.step_budget == 17
    assert base_task.target_depth == pytest.approx(sim_task.target_depth * base_task.scale)
    np.testing.assert_allclose(base_task.axis_direction, sim_task.axis_direction)
