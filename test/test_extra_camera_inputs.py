"""perception_node's cameras beside the body (nodes/extra_camera_inputs.py) without DDS: what a camera's status
says when its CameraInfo or pose is missing or was rejected."""
import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from garment_insertion_ros.nodes.extra_camera_inputs import ExtraCamera


class _SubscriptionRecorder:
    """Stands in for the node: ExtraCamera only creates subscriptions on it."""

    def __init__(self):
        self.callbacks = {}

    def create_subscription(self, msg_type, topic, callback, qos):
        self.callbacks[topic] = callback


def _image(encoding, step, stamp_s=1):
    header = Header(stamp=Time(sec=stamp_s), frame_id='side_color_optical_frame')
    return Image(header=header, height=2, width=2, encoding=encoding, step=step, data=bytes(step * 2))


def test_a_rejected_camera_info_is_reported_as_rejected_until_a_valid_one_comes():
    node = _SubscriptionRecorder()
    camera = ExtraCamera(node, 'side', sync_tolerance_s=0.01)
    node.callbacks['side/color/image_raw'](_image('rgb8', 6))
    node.callbacks['side/aligned_depth_to_color/image_raw'](_image('16UC1', 4))
    assert camera.band_points(None, 10 ** 9, 0.25, None) is None
    assert camera.problem == 'no CameraInfo yet'
    node.callbacks['side/color/camera_info'](CameraInfo(width=2, height=2, k=[0.0] * 9))   # focal length 0
    assert camera.band_points(None, 10 ** 9, 0.25, None) is None
    assert camera.problem.startswith('CameraInfo rejected'), camera.problem
    node.callbacks['side/color/camera_info'](CameraInfo(width=2, height=2, k=[2.0, 0, 1, 0, 2.0, 1, 0, 0, 1]))
    assert camera.band_points(None, 10 ** 9, 0.25, None) is None
    assert camera.problem == 'no pose yet' and np.isclose(camera.intrinsics.fx, 2.0)
