"""Declaring node parameters with descriptions and ranges, validating them, loading config/*.yaml.

A node lists its parameters once as ``ParamSpec``s; ``declare_parameters`` declares them (with a
ParameterDescriptor carrying the description and an IntegerRange / FloatingPointRange) and installs
an on-set-parameters validator. rclpy itself already refuses out-of-range numbers of a ranged
descriptor; the validator adds allowed choices for strings and names the allowed range in every
refusal. Parameter files are the ROS ``node_name: ros__parameters:`` YAML, passed to rclpy with
``--ros-args --params-file`` (the same on a colcon install and under pip).
"""
import sys
from dataclasses import dataclass
from pathlib import Path

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from garment_insertion_ros.ros.paths import config_file

_INT64_MIN, _INT64_MAX = -2 ** 63, 2 ** 63 - 1
_LIST_TYPES = {'string': Parameter.Type.STRING_ARRAY, 'double': Parameter.Type.DOUBLE_ARRAY,
               'integer': Parameter.Type.INTEGER_ARRAY, 'bool': Parameter.Type.BOOL_ARRAY}


class ParameterError(ValueError):
    """A parameter value given to a node (file or command line) that its ParamSpec does not allow."""


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: its default fixes the ROS type (write 1.0, not 1, for a double)."""
    name: str
    default: object
    description: str
    min: float = None
    max: float = None
    choices: tuple = ()
    read_only: bool = False
    # An empty list default cannot tell rclpy its element type (it would become a byte array):
    # name it here, one of 'string', 'double', 'integer', 'bool'.
    list_type: str = None

    def __post_init__(self):
        if (self.min is not None or self.max is not None) and not self.is_number:
            raise ValueError(f"parameter '{self.name}': a range needs an int or float default, "
                             f'got {self.default!r}')
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"parameter '{self.name}': min {self.min} > max {self.max}")
        if self.choices and self.default not in self.choices:
            raise ValueError(f"parameter '{self.name}': default {self.default!r} not in {self.choices}")
        if isinstance(self.default, (list, tuple)) and not self.default and self.list_type not in _LIST_TYPES:
            raise ValueError(f"parameter '{self.name}': an empty list default needs list_type, one of "
                             f'{", ".join(_LIST_TYPES)}')
        problem = self.problem(self.default)
        if problem:
            raise ValueError(f'default is invalid: {problem}')

    def declared_default(self):
        """What to pass to declare_parameter: the default, or the array type for an empty list."""
        if isinstance(self.default, (list, tuple)) and not self.default:
            return _LIST_TYPES[self.list_type]
        return list(self.default) if isinstance(self.default, tuple) else self.default

    @property
    def is_number(self):
        return isinstance(self.default, (int, float)) and not isinstance(self.default, bool)

    def range_text(self):
        low = '-inf' if self.min is None else self.min
        high = 'inf' if self.max is None else self.max
        return f'[{low}, {high}]'

    def allowed_text(self):
        kind = type(self.default).__name__
        if self.choices:
            return f'{kind}, one of ' + ', '.join(map(str, self.choices))
        if self.min is not None or self.max is not None:
            return f'{kind} in {self.range_text()}'
        return kind

    def descriptor(self):
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(map(str, self.choices))
        if self.min is None and self.max is None:
            return descriptor
        if isinstance(self.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=_INT64_MIN if self.min is None else int(self.min),
                to_value=_INT64_MAX if self.max is None else int(self.max), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=-float('inf') if self.min is None else float(self.min),
                to_value=float('inf') if self.max is None else float(self.max), step=0.0)]
        return descriptor

    def problem(self, value):
        """Why ``value`` is not acceptable, or None."""
        if self.is_number:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"'{self.name}' must be a number, got {value!r}"
            if isinstance(self.default, int) and not isinstance(value, int):
                return f"'{self.name}' must be an integer, got {value!r}"
            if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
                return f"'{self.name}' = {value} is outside the allowed range {self.range_text()}"
        if self.choices and value not in self.choices:
            return f"'{self.name}' = {value!r} is not one of: {', '.join(map(str, self.choices))}"
        return None


def parameter_validator(specs):
    """An on-set-parameters callback refusing values that ``specs`` do not allow (others pass)."""
    by_name = {spec.name: spec for spec in specs}

    def validate(parameters):
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            problem = spec.problem(parameter.value) if spec else None
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)
    return validate


def declare_parameters(node, specs):
    """Declare every spec on ``node`` (values from --params-file / -p override the defaults), install
    the validator, and return {name: value}. A given value of the wrong type, out of range or not
    among the choices raises ParameterError naming the parameter and what is allowed."""
    specs = tuple(specs)
    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.declared_default(), spec.descriptor()).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ParameterError(f"node {node.get_name()}: parameter '{spec.name}' (allowed: "
                                 f'{spec.allowed_text()}) was given a bad value: {exc}') from None
        if value is None and spec.list_type:  # empty-list default and no override
            value = []
        problem = spec.problem(value)
        if problem:  # choices are not in the descriptor, so rclpy lets them through
            raise ParameterError(f'node {node.get_name()}: {problem}')
        values[spec.name] = value
    node.add_on_set_parameters_callback(parameter_validator(specs))
    return values


# --- parameter files -------------------------------------------------------------------------------

def params_file_args(path):
    return ['--ros-args', '--params-file', str(path)]


def default_params_file(node_name):
    """config/<node_name>.yaml, or None when the package ships none."""
    try:
        return config_file(node_name)
    except FileNotFoundError:
        return None


def with_default_params(args, node_name):
    """Command-line args for ``rclpy.init`` with config/<node_name>.yaml loaded first, so that any
    --params-file or -p the user gives still overrides it. ``args`` None means sys.argv."""
    args = list(sys.argv if args is None else args)
    path = default_params_file(node_name)
    if path is None:
        return args
    program, rest = (args[:1], args[1:]) if args and not args[0].startswith('-') else ([], args)
    return program + params_file_args(path) + ['--'] + rest


def read_node_parameters(path, node_name):
    """The ros__parameters a file gives ``node_name`` (its '/**' section, then '/**/<node_name>' - the node in any
    namespace - then the node's own, each merged over the one before).

    Plain YAML reading, for checking shipped configs in tests without starting ROS.
    """
    text = Path(path).read_text()
    try:
        document = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f'{path} is not valid YAML: {exc}') from None
    if not isinstance(document, dict):
        raise ValueError(f'{path}: expected a mapping of node names, got {type(document).__name__}')
    merged = {}
    for key in ('/**', '/**/' + node_name.lstrip('/'), node_name, '/' + node_name.lstrip('/')):
        section = document.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise ValueError(f"{path}: section '{key}' must contain 'ros__parameters:'")
        merged.update(_flatten(section['ros__parameters'] or {}))
    return merged


def _flatten(mapping, prefix=''):
    """Nested YAML maps are dotted parameter names in ROS 2 ('a: {b: 1}' is 'a.b')."""
    flat = {}
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def check_parameters(values, specs):
    """Problems (list of str) with file ``values`` against ``specs``: unknown names, wrong types
    (an int in the file for a double parameter is refused by rclpy), values out of range or choices."""
    by_name = {spec.name: spec for spec in specs}
    problems = [f"unknown parameter '{name}'" for name in values if name not in by_name]
    for name, value in values.items():
        spec = by_name.get(name)
        if spec is None:
            continue
        if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
            problems.append(f"'{name}' = {value} is an integer; write {float(value)} (the parameter is a double)")
        elif type(value) is not type(spec.default) and not (spec.is_number and isinstance(value, float)) \
                and not (isinstance(spec.default, (list, tuple)) and isinstance(value, list)):
            problems.append(f"'{name}' = {value!r} has type {type(value).__name__}, "
                            f'expected {type(spec.default).__name__}')
        else:
            problem = spec.problem(value)
            if problem:
                problems.append(problem)
    return problems
