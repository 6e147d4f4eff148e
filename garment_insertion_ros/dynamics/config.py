"""Loads ``config/dynamics.yaml`` (graph radii, model sizes, training hyper-parameters).

The file is looked up in the source tree first, then in the installed share/ folder, so the same code
works from a checkout and from a colcon/pip install.
"""
import copy
import os

import yaml

_PACKAGE = 'garment_insertion_ros'


def default_config_path():
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', '..', 'config', 'dynamics.yaml')]
    try:
        from ament_index_python.packages import get_package_share_directory  # only on a ROS install
        candidates.append(os.path.join(get_package_share_directory(_PACKAGE), 'config', 'dynamics.yaml'))
    except Exception:  # noqa: BLE001 - ament is optional
        pass
    import sys
    candidates.append(os.path.join(sys.prefix, 'share', _PACKAGE, 'config', 'dynamics.yaml'))
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError('config/dynamics.yaml not found; looked in: ' + ', '.join(candidates))


def load_config(path=None):
    """The whole dynamics config as a plain dict (sections: graph, models, training)."""
    path = path or default_config_path()
    with open(path) as f:
        config = yaml.safe_load(f)
    for section in ('graph', 'models', 'training'):
        if section not in config:
            raise ValueError(f'{path}: missing section {section!r}')
    return config


def model_config(config, model_name):
    """Graph + architecture settings for one model: what a checkpoint must record to rebuild it."""
    if model_name not in config['models']:
        raise ValueError(f'unknown model {model_name!r}; known: {sorted(config["models"])}')
    return {'model': model_name, 'graph': copy.deepcopy(config['graph']),
            'architecture': copy.deepcopy(config['models'][model_name])}
