"""mpc_node's outputs against the stand-in rig: the model in-process by parameter, RViz markers and the
status message."""
import json

from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from helpers.polling import wait_until
from node_fixtures import (Collector, assert_all_targets_safe, rig, start_planner, untrained_checkpoint,  # noqa: F401
                           wait_targets)


def test_in_process_model_markers_and_status(processes, rig, ros_node, tmp_path):
    checkpoint = untrained_checkpoint(tmp_path / 'argcn.pt')
    node = ros_node('mpc_outputs')
    markers = Collector(node, MarkerArray, '/mpc/markers', 10)
    statuses = Collector(node, String, '/mpc/status', 10)
    start_planner(processes, rig, controller='mpc', dynamics='in_process', checkpoint=str(checkpoint))
    wait_targets(rig, 2, 90)
    status = json.loads(statuses.last().data)
    assert status['controller'] == 'mpc' and status['dynamics'] == 'in_process'
    for key in ('state', 'hold_reason', 'step', 'cost', 'frame_to_target_ms', 'controller_ms', 'guard_rejections'):
        assert key in status
    latest = wait_until(markers.last, 10, message='markers')
    by_namespace = {m.ns: m for m in latest.markers}
    assert set(by_namespace) == {'candidates', 'chosen_target', 'chosen_prediction', 'body_axis'}
    assert by_namespace['candidates'].type == Marker.POINTS and len(by_namespace['candidates'].points) > 10
    assert len(by_namespace['chosen_prediction'].points) == len(rig.opening) + 1  # closed ring
    assert all(m.header.frame_id == 'base' for m in latest.markers)
    assert_all_targets_safe(rig)
