"""mpc_node's outputs against the stand-in rig: the model in-process by parameter, RViz markers and the
status message."""
import json

import yaml
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from garment_insertion_ros.control.config import load_control_config
from helpers.polling import wait_until
from node_fixtures import (Collector, assert_all_targets_safe, rig, start_planner, untrained_checkpoint,  # noqa: F401
                           wait_targets)


def test_in_process_model_markers_and_status(processes, rig, ros_node, tmp_path):
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    # A control config of the user's own (40 candidates per decision instead of the shipped 512); the
    # node's n_candidates parameter overrides it (0 would keep the config's value).
    control = load_control_config()
    control['mpc']['n_candidates'] = 40
    (tmp_path / 'control.yaml').write_text(yaml.safe_dump(control))
    node = ros_node('mpc_outputs')
    markers = Collector(node, MarkerArray, '/mpc_node/markers', 10)
    statuses = Collector(node, String, '/mpc_node/status', 10)
    start_planner(processes, rig, controller='mpc', dynamics='in_process', checkpoint=str(checkpoint),
                  control_config=str(tmp_path / 'control.yaml'), n_candidates=24)
    wait_targets(rig, 2, 90)
    status = json.loads(statuses.last().data)
    assert status['controller'] == 'mpc' and status['dynamics'] == 'in_process'
    for key in ('state', 'hold_reason', 'step', 'cost', 'frame_to_target_ms', 'controller_ms', 'guard_rejections'):
        assert key in status
    latest = wait_until(markers.last, 10, message='markers')
    by_namespace = {m.ns: m for m in latest.markers}
    assert set(by_namespace) == {'candidates', 'chosen_target', 'chosen_prediction', 'body_axis'}
    assert by_namespace['candidates'].type == Marker.POINTS
    assert 10 < len(by_namespace['candidates'].points) <= 2 * 24       # both grippers of each candidate
    assert len(by_namespace['chosen_prediction'].points) == len(rig.opening) + 1  # closed ring
    assert all(m.header.frame_id == 'base' for m in latest.markers)
    assert_all_targets_safe(rig)
