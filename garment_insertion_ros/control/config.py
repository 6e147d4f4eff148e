"""Loading config/control.yaml: defaults live in that file; callers may override sections."""
import copy
import os

import yaml

_PACKAGE = 'garment_insertion_ros'


def default_config_path():
    """config/control.yaml of the source tree, else the installed share/ copy."""
    here = os.path.dirname(os.path.abspath(__file__))
    source = os.path.normpath(os.path.join(here, '..', '..', 'config', 'control.yaml'))
    if os.path.exists(source):
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory(_PACKAGE), 'config', 'control.yaml')
    except Exception:  # noqa: BLE001 - no ament index outside a ROS install
        import sys
        return os.path.join(sys.prefix, 'share', _PACKAGE, 'config', 'control.yaml')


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
