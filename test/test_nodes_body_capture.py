"""The body captured before the garment comes in, over DDS: fake_robot_node (garment_after_body_capture) shows
the body alone until perception_node has published its body cloud, then the garment. The cloud covers the
true head from its top down to the ears' level within the clearance margin perception reports with it (from a
first frame with the gown held above the head it misses the face under the band by centimetres:
test_perception_sim_observer.py), and the opening is found once the garment is in view."""
import json

import numpy as np
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos
from helpers.polling import wait_until
from node_fixtures import Collector, start_node

EARS_BELOW_TOP_M = 0.13        # gown_head's target depth


def test_the_body_is_captured_before_the_garment_is_brought_into_view(processes, ros_node):
    node = ros_node('body_capture_check')
    body = Collector(node, PointCloud2, '/perception/body_points', latched_qos())
    opening = Collector(node, PointCloud2, '/perception/opening_points', sensor_data_qos())
    truth = Collector(node, PointCloud2, '/sim/body_points', latched_qos())
    status = Collector(node, String, '/perception_node/status', 10)
    robot = start_node(processes, 'fake_robot_node', {'scene': 'gown_head', 'garment_after_body_capture': True})
    perception = start_node(processes, 'perception_node')
    wait_until(lambda: body.count() and opening.count() and truth.count() and status.count(), 120,
               message=f'a body cloud, then an opening (robot log:\n{robot.output}\n'
                       f'perception log:\n{perception.output})')
    # stamps, not arrival times: the body's frame came first. The first body cloud received need not be the
    # captured one (body tracking republishes it moved, on a latched topic of depth 1, and DDS discovery may
    # match this subscriber after that); perception's status says which frame the body was captured from.
    reports = [json.loads(m.data) for m in status.messages]
    captured = {r['body_capture_stamp_ns'] for r in reports if r.get('body_capture_stamp_ns') is not None}
    assert len(captured) == 1, captured
    assert captured.pop() < time_msg_to_ns(opening.messages[0].header.stamp)
    # the status counts are cumulative: a frame of the body alone was refused for having no garment in it
    assert any(r['errors'] >= 1 and 'garment colour' in (r['last_error'] or '') for r in reports), reports[-1]
    cloud = pointcloud2_to_xyz(body.messages[0])
    head = pointcloud2_to_xyz(truth.last())
    head = head[head[:, 2] > head[:, 2].max() - EARS_BELOW_TOP_M]
    gaps = np.linalg.norm(head[:, None] - cloud[None], axis=2).min(axis=1)
    margin = max(r['body_clearance_margin_m'] or 0.0 for r in reports)
    assert gaps.max() < margin + 0.01, (gaps.max(), margin)
    assert 'the garment comes into view' in robot.output
