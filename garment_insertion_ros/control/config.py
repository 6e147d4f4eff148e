"""Loading config/control.yaml: defaults live in that file; callers may override sections."""
import copy

import yaml

from garment_insertion_ros.ros.paths import config_file


def default_config_path():
    """config/control.yaml, found by the package's one shipped-file lookup (ros/paths.py)."""
    return str(config_file('control.yaml'))


def _merge(base, override):
    for key, value in (override or {}).items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = copy.deepcopy(value)
    return base


def load_control_config(path=None, overrides=None):
    """The control config as a dict of sections, with ``overrides`` merged in recursively."""
    with open(path or default_config_path()) as f:
        config = yaml.safe_load(f) or {}
    return _merge(config, overrides)
