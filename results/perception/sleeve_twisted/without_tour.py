"""evaluate-control with perception as it was before the band tour (``opening.max_grasp_gap_m`` 0), for the
comparison in results/perception/README.md ("a twisted sleeve seen as a figure eight"); run with --workers 1 so
the setting holds in the process that runs the trials.

    .venv/bin/python results/perception/sleeve_twisted/without_tour.py EVALUATE-CONTROL ARGS...
"""
import sys

from garment_insertion_ros import cli
from garment_insertion_ros.perception import config as perception_config

original = perception_config.PerceptionConfig.from_yaml.__func__


def without_tour(cls, path=None, overrides=None):
    overrides = dict(overrides or {})
    overrides['opening'] = dict(overrides.get('opening') or {}, max_grasp_gap_m=0.0)
    return original(cls, path, overrides)


perception_config.PerceptionConfig.from_yaml = classmethod(without_tour)
sys.exit(cli.main(['evaluate-control'] + sys.argv[1:]))
