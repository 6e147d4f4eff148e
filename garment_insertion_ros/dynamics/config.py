"""Loads ``config/dynamics.yaml`` (graph radii, model sizes, training hyper-parameters), found by the
package's one shipped-file lookup (ros/paths.py: checkout, colcon install or pip install alike).
"""
import copy

import yaml

from garment_insertion_ros.ros.paths import config_file


def default_config_path():
    return str(config_file('dynamics.yaml'))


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
