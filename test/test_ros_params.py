"""Parameter specs, on-set validation and ros__parameters YAML loading (locating config/:
test_package_files.py)."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from garment_insertion_ros.nodes import bag_player_node
from garment_insertion_ros.ros import paths
from garment_insertion_ros.ros.params import (
    ParameterError, ParamSpec, check_parameters, declare_parameters, params_file_args, read_node_parameters,
    with_default_params)

SPECS = (
    ParamSpec('rate_hz', 10.0, 'camera rate', min=0.5, max=60.0),
    ParamSpec('points', 64, 'opening points', min=8, max=512),
    ParamSpec('controller', 'mpc', 'which controller', choices=('mpc', 'mpc_centroid', 'visual_feedback')),
    ParamSpec('frame', 'base', 'output frame'),
    ParamSpec('topics', [], 'topics', list_type='string'),
)

PARAMS_YAML = """
/**:
  ros__parameters:
    frame: world
test_params_node:
  ros__parameters:
    rate_hz: 30.0
    points: 128
    controller: visual_feedback
    topics: [/camera/color, /camera/depth]
"""


def _node_with_args(ros_domain_id, args, name='test_params_node'):
    context = Context()
    rclpy.init(args=args, context=context, domain_id=ros_domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    return Node(name, context=context), context


@pytest.fixture
def make_node(ros_domain_id):
    created = []

    def make(args, name='test_params_node'):
        node, context = _node_with_args(ros_domain_id, args, name)
        created.append((node, context))
        return node
    yield make
    for node, context in created:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_descriptor_carries_description_and_typed_range():
    float_range = SPECS[0].descriptor().floating_point_range[0]
    assert (float_range.from_value, float_range.to_value) == (0.5, 60.0)
    int_range = SPECS[1].descriptor().integer_range[0]
    assert (int_range.from_value, int_range.to_value) == (8, 512)
    assert SPECS[0].descriptor().description == 'camera rate'
    assert 'visual_feedback' in SPECS[2].descriptor().additional_constraints
    assert not SPECS[3].descriptor().floating_point_range and not SPECS[3].descriptor().integer_range


def test_spec_rejects_inconsistent_definitions():
    with pytest.raises(ValueError, match='a range needs an int or float default'):
        ParamSpec('name', 'x', 'd', min=0)
    with pytest.raises(ValueError, match='min 2 > max 1'):
        ParamSpec('n', 1, 'd', min=2, max=1)
    with pytest.raises(ValueError, match='an empty list default needs list_type'):
        ParamSpec('topics', [], 'd')


def test_params_file_values_override_defaults(tmp_path, make_node):
    params_file = tmp_path / 'params.yaml'
    params_file.write_text(PARAMS_YAML)
    node = make_node(params_file_args(params_file))
    values = declare_parameters(node, SPECS)
    assert values == {'rate_hz': 30.0, 'points': 128, 'controller': 'visual_feedback', 'frame': 'world',
                      'topics': ['/camera/color', '/camera/depth']}


def test_defaults_without_a_file(make_node):
    values = declare_parameters(make_node([]), SPECS)
    assert values == {'rate_hz': 10.0, 'points': 64, 'controller': 'mpc', 'frame': 'base', 'topics': []}


def test_set_parameters_refuses_out_of_range_and_bad_choices_with_the_allowed_values(make_node):
    node = make_node([])
    declare_parameters(node, SPECS)
    too_fast, = node.set_parameters([Parameter('rate_hz', value=500.0)])
    assert not too_fast.successful and '60.0' in too_fast.reason and '0.5' in too_fast.reason
    too_few, = node.set_parameters([Parameter('points', value=2)])
    assert not too_few.successful and '8' in too_few.reason and '512' in too_few.reason
    bad_choice, = node.set_parameters([Parameter('controller', value='pid')])
    assert not bad_choice.successful
    assert bad_choice.reason == "'controller' = 'pid' is not one of: mpc, mpc_centroid, visual_feedback"
    fine, = node.set_parameters([Parameter('rate_hz', value=15.0)])
    assert fine.successful and node.get_parameter('rate_hz').value == 15.0


@pytest.mark.parametrize('override, message', [
    ('rate_hz: 90.0', "parameter 'rate_hz' \\(allowed: float in \\[0.5, 60.0\\]\\)"),
    ('rate_hz: 30', "expecting type 'DOUBLE'"),
    ('controller: pid', "'controller' = 'pid' is not one of"),
])
def test_bad_file_values_raise_parameter_error(tmp_path, make_node, override, message):
    params_file = tmp_path / 'params.yaml'
    params_file.write_text(f'test_params_node:\n  ros__parameters:\n    {override}\n')
    with pytest.raises(ParameterError, match=message):
        declare_parameters(make_node(params_file_args(params_file)), SPECS)


def test_user_params_file_overrides_the_shipped_default(tmp_path, make_node):
    user_file = tmp_path / 'mine.yaml'
    user_file.write_text('bag_player:\n  ros__parameters:\n    rate: 3.0\n')
    args = with_default_params(['bag_player_node', '--ros-args', '--params-file', str(user_file)],
                               'bag_player_node')
    assert str(paths.config_file('bag_player_node')) in args
    node = make_node(args, name='bag_player')
    values = declare_parameters(node, bag_player_node.PARAMETERS)
    assert values['rate'] == 3.0 and values['loop'] is False


def test_shipped_bag_player_config_matches_its_specs():
    values = read_node_parameters(paths.config_file('bag_player_node'), 'bag_player')
    assert set(values) == {spec.name for spec in bag_player_node.PARAMETERS}
    assert check_parameters(values, bag_player_node.PARAMETERS) == []


def test_read_and_check_parameters_report_problems(tmp_path):
    params_file = tmp_path / 'p.yaml'
    params_file.write_text('n:\n  ros__parameters:\n    rate_hz: 5\n    points: 1000\n    typo: 1\n'
                           '    nested: {a: 1}\n')
    values = read_node_parameters(params_file, 'n')
    assert values == {'rate_hz': 5, 'points': 1000, 'typo': 1, 'nested.a': 1}
    problems = check_parameters(values, SPECS)
    assert "unknown parameter 'typo'" in problems
    assert "'rate_hz' = 5 is an integer; write 5.0 (the parameter is a double)" in problems
    assert "'points' = 1000 is outside the allowed range [8, 512]" in problems
    params_file.write_text('n:\n  rate_hz: 5\n')
    with pytest.raises(ValueError, match="must contain 'ros__parameters:'"):
        read_node_parameters(params_file, 'n')

