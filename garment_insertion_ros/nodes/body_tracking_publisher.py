"""perception_node's body tracking (perception/body_tracking.py) on ROS: its parameters, topics and message
conversions. perception_node hands it every frame after the body capture; the rules live in the core.

Publishes, stamped with the camera frame, in perception_node's ``output_frame`` (base through /camera/pose,
or the image's own frame):
  /perception/body_points          sensor_msgs/PointCloud2 (perception_node's latched publisher): the captured
                                   body cloud moved to where the body is, on every tracked frame. A frame whose
                                   registration failed publishes nothing (fail closed: a consumer sees the
                                   cloud's stamp age and must hold)
  /perception/body_pose            geometry_msgs/PoseStamped: the body's rigid displacement since its capture
                                   (identity at capture: current = pose * captured)
  /perception/body_velocity        geometry_msgs/TwistStamped: linear = velocity (m/s) of the captured cloud's
                                   centroid, angular (rad/s)
  /perception_node/body_tracking_status std_msgs/String JSON per frame: ok, status (captured, tracking, or the
                                   failure: too_few_points, low_fitness, high_rmse, jump, stale_frame,
                                   not_captured, error), detail, fitness, inlier_rmse_mm, points, translation_mm,
                                   rotation_deg, speed_mps, angular_speed, timings_ms, frames, tracked, failures
The camera is taken to stay where /camera/pose says (the pose is tracked in the camera frame).
"""
import json

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from std_msgs.msg import String

from garment_insertion_ros.perception.body_tracking import BodyTracker, BodyTrackingConfig, body_surface_points
from garment_insertion_ros.perception.errors import PerceptionError
from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.params import ParamSpec
from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.qos import sensor_data_qos
from garment_insertion_ros.ros.poses import matrix_to_pose_stamped

BODY_TRACKING_PARAMETERS = (
    ParamSpec('body_tracking', True, 'track the body on every frame after its capture and publish the moved cloud, '
              'its pose and velocity (false: the body cloud is published once, as captured)', read_only=True),
    ParamSpec('body_tracking_period_s', 0.0, 'track at most one frame per this period of frame stamps (s); 0: '
              'every frame', min=0.0, max=60.0),
    ParamSpec('body_tracking_min_points', 60, 'a frame with fewer body surface points (after thinning) fails '
              'tracking', min=6, max=1000000),
    ParamSpec('body_tracking_min_fitness', 0.5, "a registration matching less than this share of the frame's body "
              'points fails', min=0.0, max=1.0),
    ParamSpec('body_tracking_max_rmse', 0.006, 'a registration with a larger inlier RMSE (m) fails', min=0.0001,
              max=0.1),
    ParamSpec('body_tracking_max_speed', 0.5, 'a pose whose centroid moved faster (m/s) since the last tracked frame '
              'fails (a jump)', min=0.001, max=10.0),
    ParamSpec('body_tracking_max_angular_speed', 2.0, 'a pose that turned faster (rad/s) since the last tracked frame '
              'fails (a jump)', min=0.001, max=100.0),
)


def tracking_config(params):
    """The core's BodyTrackingConfig for the node's parameters."""
    return BodyTrackingConfig(min_points=int(params['body_tracking_min_points']),
                              min_fitness=float(params['body_tracking_min_fitness']),
                              max_rmse_m=float(params['body_tracking_max_rmse']),
                              max_speed_mps=float(params['body_tracking_max_speed']),
                              max_angular_speed=float(params['body_tracking_max_angular_speed']))


def twist_message(linear, angular, frame_id, stamp):
    msg = TwistStamped()
    msg.header.frame_id, msg.header.stamp = frame_id, stamp
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in linear)
    msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(v) for v in angular)
    return msg


class BodyTrackingPublisher:
    """``on_frame`` after perception_node's body capture; ``active`` says whether it publishes the body cloud
    (then perception_node's own one-time publication of the captured cloud must not happen)."""

    def __init__(self, node, params, pipeline, body_publisher):
        self.node, self.params, self.pipeline = node, params, pipeline
        self.active = bool(params['body_tracking'])
        self.tracker = BodyTracker(tracking_config(params))
        self.body_pub = body_publisher
        self._captured = None             # the pipeline's body cloud the tracker was captured with
        self.counts = {'frames': 0, 'tracked': 0, 'failures': 0}
        if not self.active:
            return
        self.pose_pub = node.create_publisher(PoseStamped, 'perception/body_pose', sensor_data_qos())
        self.velocity_pub = node.create_publisher(TwistStamped, 'perception/body_velocity', sensor_data_qos())
        self.status_pub = node.create_publisher(String, '~/body_tracking_status', 10)

    def on_frame(self, rgb, depth, intrinsics, header, base_T_camera):
        """Track one frame (the pipeline has its body by now) and publish; never raises."""
        if not self.active or self.pipeline.body is None:
            return
        stamp_s = time_msg_to_ns(header.stamp) * 1e-9
        last = self.tracker.last
        if self._captured is self.pipeline.body and last is not None and \
                stamp_s - last.stamp_s < self.params['body_tracking_period_s']:
            return
        self.counts['frames'] += 1
        try:
            config = tracking_config(self.params)
            if config != self.tracker.config:
                self.tracker.config = config
            surface = body_surface_points(rgb, depth, intrinsics, self.pipeline.config, config)
            if self._captured is not self.pipeline.body:        # a new capture (first frame, capture service)
                result = self.tracker.capture(surface, self.pipeline.body, stamp_s)
                self._captured = self.pipeline.body
            else:
                result = self.tracker.track(surface, stamp_s)
        except (ValueError, PerceptionError) as exc:
            self.counts['failures'] += 1
            return self._publish_status({'ok': False, 'status': 'error', 'detail': str(exc)})
        if not result.ok:
            self.counts['failures'] += 1
            return self._publish_status(result.summary())
        self.counts['tracked'] += 1
        self._publish(result, header, base_T_camera)
        self._publish_status(result.summary())

    def _publish(self, result, header, base_T_camera):
        frame_id = self.params['base_frame'] if base_T_camera is not None else header.frame_id
        body, pose = result.body, result.pose
        linear, angular = result.linear_velocity, result.angular_velocity
        if base_T_camera is not None:
            body = transform_points(body, base_T_camera)
            pose = base_T_camera @ pose @ np.linalg.inv(base_T_camera)
            linear, angular = base_T_camera[:3, :3] @ linear, base_T_camera[:3, :3] @ angular
        self.body_pub.publish(xyz_to_pointcloud2(np.asarray(body, np.float32), frame_id, header.stamp))
        self.pose_pub.publish(matrix_to_pose_stamped(pose, frame_id, header.stamp))
        self.velocity_pub.publish(twist_message(linear, angular, frame_id, header.stamp))

    def _publish_status(self, summary):
        status = dict(summary, **self.counts)
        self.status_pub.publish(String(data=json.dumps(status)))
