"""The shipped ros__parameters files and the launch file agree with the nodes' declared parameters."""
import ast
from pathlib import Path

import pytest

from garment_insertion_ros.nodes import dynamics_node, mpc_node, perception_node
from garment_insertion_ros.ros.params import check_parameters, read_node_parameters

ROOT = Path(__file__).resolve().parents[1]
NODES = (perception_node, dynamics_node, mpc_node)


@pytest.mark.parametrize('module', NODES, ids=lambda m: m.NODE_NAME)
def test_shipped_config_sets_every_declared_parameter_within_its_range(module):
    values = read_node_parameters(ROOT / 'config' / f'{module.NODE_NAME}.yaml', module.NODE_NAME)
    assert check_parameters(values, module.PARAMETERS) == []
    assert sorted(values) == sorted(spec.name for spec in module.PARAMETERS)
    assert all(spec.description for spec in module.PARAMETERS)


def test_launch_file_starts_the_stack_with_its_configs():
    """The four nodes, with arm_bridge_node in place of the fake robot for a real one."""
    source = (ROOT / 'launch' / 'garment_insertion.launch.py').read_text()
    tree = ast.parse(source)
    executables = {kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
                   for kw in node.keywords if kw.arg == 'executable'}
    assert executables == {'fake_robot_node', 'arm_bridge_node', 'perception_node', 'dynamics_node', 'mpc_node'}
    setup = (ROOT / 'setup.py').read_text()
    for name in executables:
        assert f"'{name} = garment_insertion_ros.nodes.{name}:main'" in setup
        assert (ROOT / 'config' / f'{name}.yaml').is_file()
