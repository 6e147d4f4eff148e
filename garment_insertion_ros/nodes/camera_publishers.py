"""The topics of one simulated RGB-D camera, as a RealSense driver with ``align_depth`` names them under its
namespace: ``<ns>/color/image_raw`` (rgb8), ``<ns>/aligned_depth_to_color/image_raw`` (REP 118),
``<ns>/color/camera_info`` (sensor-data QoS) and ``<ns>/pose`` (base_T_camera, latched, sent again only when
it changes): there is no tf2 on PyPI, so the pose stands in for the static transform."""
import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image

from garment_insertion_ros.ros.camera_info import Intrinsics, intrinsics_to_camera_info
from garment_insertion_ros.ros.image import metres_to_depth_image, numpy_to_image
from garment_insertion_ros.ros.poses import matrix_to_pose_stamped
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos


class CameraPublishers:
    def __init__(self, node, namespace, frame_id, depth_encoding, base_frame):
        sensor = sensor_data_qos()
        self.colour = node.create_publisher(Image, f'{namespace}/color/image_raw', sensor)
        self.depth = node.create_publisher(Image, f'{namespace}/aligned_depth_to_color/image_raw', sensor)
        self.info = node.create_publisher(CameraInfo, f'{namespace}/color/camera_info', sensor)
        self.pose = node.create_publisher(PoseStamped, f'{namespace}/pose', latched_qos())
        self.frame_id, self.depth_encoding, self.base_frame = frame_id, depth_encoding, base_frame
        self._pose_sent = None

    def publish(self, frame, base_T_camera, stamp):
        """One CameraFrame (sim/camera.py) stamped ``stamp``; ``base_T_camera`` (4, 4), metres."""
        fx, fy, cx, cy, width, height = frame.intrinsics
        intrinsics = Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=int(width), height=int(height))
        rgb = np.ascontiguousarray(frame.rgb, dtype=np.uint8)
        self.colour.publish(numpy_to_image(rgb, 'rgb8', self.frame_id, stamp))
        self.depth.publish(metres_to_depth_image(frame.depth, self.depth_encoding, self.frame_id, stamp))
        self.info.publish(intrinsics_to_camera_info(intrinsics, self.frame_id, stamp))
        key = np.round(base_T_camera, 9).tobytes()
        if key != self._pose_sent:
            self.pose.publish(matrix_to_pose_stamped(base_T_camera, self.base_frame, stamp))
            self._pose_sent = key

    def wanted(self):
        """Whether anyone subscribes to the images (a camera beside the body is rendered only then)."""
        return self.colour.get_subscription_count() > 0 or self.depth.get_subscription_count() > 0

    def forget_pose(self):
        """Send the pose again with the next frame (after a reset)."""
        self._pose_sent = None


def extra_camera_names(extra_cameras):
    """The namespaces of a scene's extra cameras: extra_camera_1, extra_camera_2, ... (perception_node's
    ``extra_cameras`` parameter takes the same names)."""
    return [f'extra_camera_{index}' for index in range(1, len(extra_cameras) + 1)]


def scene_extra_cameras(scene):
    """perception_node's parameters for the cameras the fake robot publishes beside the body of ``scene`` (a
    name or path): ``{'extra_cameras': [...]}``, or {} for a scene without any."""
    from garment_insertion_ros.sim.scene import load_scene
    names = extra_camera_names(load_scene(scene).extra_cameras)
    return {'extra_cameras': names} if names else {}
