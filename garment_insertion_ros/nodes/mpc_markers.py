"""RViz markers of one planner decision (visualization_msgs/MarkerArray on /mpc_node/markers), namespaces:
- ``candidates``: the sampled gripper targets (POINTS, grey; both grippers);
- ``chosen_target``: the two published targets (SPHERE_LIST, yellow);
- ``chosen_prediction``: the opening predicted for the chosen action (LINE_STRIP closed, red);
- ``body_axis``: the task's body axis from its origin to the target depth (ARROW, blue).
"""
import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray


def _points(array):
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(array, float).reshape(-1, 3)]


def _marker(frame_id, stamp, namespace, kind, colour, size):
    marker = Marker(ns=namespace, id=0, type=kind, action=Marker.ADD)
    marker.header.frame_id, marker.header.stamp = frame_id, stamp
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = float(size)
    marker.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=1.0)
    return marker


def planner_markers(frame_id, stamp, task, candidates=None, chosen_target=None, chosen_prediction=None):
    size = 0.05 * task.scale  # marker sizes follow the opening size
    markers = []
    if candidates is not None and len(candidates):
        marker = _marker(frame_id, stamp, 'candidates', Marker.POINTS, (0.6, 0.6, 0.6), size * 0.5)
        marker.points = _points(candidates)
        markers.append(marker)
    if chosen_target is not None:
        marker = _marker(frame_id, stamp, 'chosen_target', Marker.SPHERE_LIST, (1.0, 0.9, 0.0), size * 1.5)
        marker.points = _points(chosen_target)
        markers.append(marker)
    if chosen_prediction is not None:
        marker = _marker(frame_id, stamp, 'chosen_prediction', Marker.LINE_STRIP, (1.0, 0.1, 0.1), size * 0.4)
        ring = np.asarray(chosen_prediction, float).reshape(-1, 3)
        marker.points = _points(np.vstack([ring, ring[:1]]))
        markers.append(marker)
    arrow = _marker(frame_id, stamp, 'body_axis', Marker.ARROW, (0.1, 0.3, 1.0), size)
    arrow.scale.y, arrow.scale.z = size * 2, size * 2  # shaft diameter, head diameter, head length
    arrow.points = _points([task.axis_origin, task.axis_origin + task.target_depth * task.axis_direction])
    markers.append(arrow)
    return MarkerArray(markers=markers)
