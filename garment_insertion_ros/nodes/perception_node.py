"""perception_node: RGB-D camera topics -> the garment opening and the body as point clouds (paper Sec. VII-B).

Subscribes (sensor-data QoS unless said):
  /camera/color/image_raw                 sensor_msgs/Image rgb8 (bgr8 accepted)
  /camera/aligned_depth_to_color/image_raw sensor_msgs/Image 16UC1 mm or 32FC1 m (REP 118), aligned to colour
  (with colour_transport / depth_transport: image_transport's CompressedImages on .../image_raw/compressed
  (jpeg, png) and .../image_raw/compressedDepth (png), as bags recorded on a robot often hold them)
  /camera/color/camera_info               sensor_msgs/CameraInfo (its D is followed: perception/geometry.py)
  /camera/pose                            geometry_msgs/PoseStamped base_T_camera (latched), for output_frame=base
  /ee_poses                               geometry_msgs/PoseArray [left, right] in base, with anchor_grippers:
                                          the grasped points of the ordering are pinned to the grippers (the
                                          pose stamped last at or before the frame), their indices fixed on
                                          the first frame after a body capture; so a frame's ordering depends
                                          on that frame and the grippers, not on which earlier frames came in
Publishes:
  /perception/body_points     sensor_msgs/PointCloud2, latched (transient local): the body, captured once from
                              the first good frame (again after /perception_node/capture_body)
  /perception/opening_points  sensor_msgs/PointCloud2 (sensor-data QoS): N_o ordered opening points every
                              frame, stamped with the frame's stamp (the latency chain starts there)
  /perception_node/processing_ms   std_msgs/Float32: time spent on the frame
  /perception_node/status          std_msgs/String JSON {frames, published, errors, last_error, reason, source,
                              timings_ms, stamp_ns (the stamp of the frame it describes; null for an input
                              that is not a frame, e.g. a bad CameraInfo), body_clearance_margin_m (what a
                              planner keeping a clearance from the body cloud should add: perception/body.py),
                              body_sample_gap_m (the part of it that is the gap between the cloud's points,
                              which a planner may compose with its clearance at right angles instead),
                              body_capture_stamp_ns (the stamp of the frame the body was captured from; null
                              before), extra_cameras ({name: 'used' or why not} for the last frame),
                              body_capture_views ({name: 'used' or why not} in the body capture)}
  With body_tracking (nodes/body_tracking_publisher.py): /perception/body_points is the captured cloud moved
  to where the body is, on every tracked frame (nothing on a frame where tracking fails), with
  /perception/body_pose, /perception/body_velocity and /perception_node/body_tracking_status.
  With extra_cameras: each camera's NAME/color/image_raw, NAME/aligned_depth_to_color/image_raw,
  NAME/color/camera_info and NAME/pose (nodes/extra_camera_inputs.py); with body.carve_with_side_cameras (the
  perception YAML) their frames of the body alone also carve the body cloud at its capture (the capture waits
  up to body_capture_wait_s for them).
Services: /perception_node/capture_body (std_srvs/Trigger): re-capture the body and restart the opening ordering.
  ~/calibrate_garment (std_srvs/Trigger): learn the garment's colour ranges from the last frame's pixels around
  the grippers (/ee_poses), set them as the garment_* parameters, re-capture the body and restart the ordering.

The garment's and the occluders' (grippers') colour ranges are parameters (garment_hue_min ... occluder_hsv_
ranges, OpenCV HSV) and replace those of the perception YAML. A frame that arrives before the first CameraInfo
is held for camera_info_wait_s and processed when one comes. The body cloud is published as soon as it is
captured, whether or not the opening is found in that frame.

Bad input (wrong encodings, sizes, a missing CameraInfo or camera pose, an opening that cannot be found)
publishes nothing for that frame and logs one clear error per kind per ``error_log_period_s``.
"""
import json
import sys
import time

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, PointCloud2
from std_msgs.msg import Float32, String
from std_srvs.srv import Trigger

from garment_insertion_ros.nodes.body_tracking_publisher import BODY_TRACKING_PARAMETERS, BodyTrackingPublisher
from garment_insertion_ros.nodes.extra_camera_inputs import ExtraCameraInputs
from garment_insertion_ros.control.watchdog import RateLimitedLogger
from garment_insertion_ros.perception.anchors import GripperAnchors
from garment_insertion_ros.perception.body import clearance_margin, sample_gap
from garment_insertion_ros.perception.calibration import CalibrationError
from garment_insertion_ros.perception.config import PerceptionConfig
from garment_insertion_ros.perception.errors import BodyViewConflict, OpeningNotFound, PerceptionError
from garment_insertion_ros.perception.geometry import Intrinsics, transform_points
from garment_insertion_ros.perception.pipeline import PerceptionPipeline
from garment_insertion_ros.ros.camera_info import camera_info_to_intrinsics
from garment_insertion_ros.ros.compressed_image import colour_message_to_rgb, depth_message_to_metres
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.colour_parameters import (COLOUR_PARAMETER_NAMES, COLOUR_PARAMETERS, colour_overrides,
                                                         colour_parameter_values)
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.ros.params import ParamSpec, declare_parameters
from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.poses import pose_array_positions, pose_to_matrix
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos


NODE_NAME = 'perception_node'
PARAMETERS = (
    ParamSpec('output_frame', 'base', 'frame of the published clouds: base (through /camera/pose) or camera '
              "(the image's frame_id)", choices=('base', 'camera')),
    ParamSpec('base_frame', 'base', 'frame_id written on clouds published in the base frame'),
    ParamSpec('perception_config', '', 'path of the perception algorithm YAML; empty = shipped '
              'config/perception.yaml'),
    ParamSpec('anchor_grippers', True, 'pin the grasped points of the opening ordering to the gripper positions '
              'on /ee_poses (base frame, through /camera/pose), so the ordering of a frame does not depend on '
              'which earlier frames were processed; false: follow the previous frame only', read_only=True),
    ParamSpec('sync_tolerance_s', 0.02, 'colour and depth images whose stamps differ by at most this are '
              'one frame', min=0.0, max=1.0),
    ParamSpec('error_log_period_s', 2.0, 'the same kind of error is logged at most once per this period',
              min=0.1, max=600.0),
    ParamSpec('colour_transport', 'raw', 'raw: sensor_msgs/Image on camera/color/image_raw; compressed: '
              'image_transport\'s CompressedImage (jpeg, png) on camera/color/image_raw/compressed',
              choices=('raw', 'compressed'), read_only=True),
    ParamSpec('depth_transport', 'raw', 'raw: sensor_msgs/Image on camera/aligned_depth_to_color/image_raw; '
              'compressedDepth: image_transport\'s CompressedImage (png) on .../image_raw/compressedDepth',
              choices=('raw', 'compressedDepth'), read_only=True),
    ParamSpec('extra_cameras', [], 'cameras beside the body whose view of the band the ring centre line also '
              'takes (nodes/extra_camera_inputs.py): names whose NAME/color/image_raw, '
              'NAME/aligned_depth_to_color/image_raw, NAME/color/camera_info and NAME/pose (latched) are read; '
              'the fake robot publishes a scene\'s as extra_camera_1, extra_camera_2, ...', list_type='string',
              read_only=True),
    ParamSpec('extra_camera_max_age_s', 0.25, 'an extra camera frame further than this (s) from the main frame '
              'is not used with it', min=0.0, max=5.0),
    ParamSpec('body_capture_wait_s', 2.0, 'with extra_cameras and body.carve_with_side_cameras: the body capture '
              'waits this long (s of frame stamps) for a frame of each of them, which carve its cloud '
              '(perception/body_views.py), then goes on without those that have none', min=0.0, max=30.0),
    ParamSpec('camera_info_wait_s', 1.0, 'a frame that arrives before the first CameraInfo is held this long '
              '(s) and processed when one comes (a driver or bag may start the images first); 0: dropped',
              min=0.0, max=10.0),
) + COLOUR_PARAMETERS + BODY_TRACKING_PARAMETERS


class PerceptionNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(self._check_colours)
        self.add_post_set_parameters_callback(self._parameters_set)
        config_path = self.params['perception_config'] or None
        self.pipeline = PerceptionPipeline(PerceptionConfig.from_yaml(config_path).with_garment(
            **colour_overrides(self.params)))
        self.report_error = RateLimitedLogger(self.get_logger().error, self.params['error_log_period_s'])
        self.report_wait = RateLimitedLogger(self.get_logger().info, self.params['error_log_period_s'])
        self.intrinsics = None
        self.base_T_camera = None
        self.body_published = False
        self._colour = self._depth = None
        self._waiting = None          # (colour, depth): the newest frame held for the first CameraInfo
        self._waiting_since = None    # monotonic s when the first frame without CameraInfo came
        self._last_frame = None       # (rgb, depth, stamp ns) of the last frame processed, for calibration
        self.counts = {'frames': 0, 'published': 0, 'errors': 0}
        self.anchors = GripperAnchors(self.params['anchor_grippers'])   # the latest /ee_poses, the grasped indices
        self.last_error = None
        self.body_margin_m = None     # perception/body.py clearance_margin of the captured cloud (status)
        self.body_sample_gap_m = None  # its sample_gap
        self.body_capture_stamp_ns = None   # the frame it was captured from (status)
        self.body_capture_views = {}  # extra camera -> 'used' or why not, in the capture (status)
        self._capture_since_ns = None  # stamp of the first frame the capture waited on the extra cameras for

        sensor = sensor_data_qos(depth=1)  # only the newest frame matters; older ones would add latency
        colour, depth = self.params['colour_transport'], self.params['depth_transport']
        self.create_subscription(*_image_topic('camera/color/image_raw', colour), self._on_colour, sensor)
        self.create_subscription(*_image_topic('camera/aligned_depth_to_color/image_raw', depth), self._on_depth,
                                 sensor)
        self.create_subscription(CameraInfo, 'camera/color/camera_info', self._on_camera_info, sensor_data_qos())
        self.create_subscription(PoseStamped, 'camera/pose', self._on_camera_pose, latched_qos())
        # The grippers gate the garment's depth and anchor the ordering (anchor_grippers).
        self.create_subscription(PoseArray, 'ee_poses', self._on_ee_poses, sensor_data_qos())
        self.body_pub = self.create_publisher(PointCloud2, 'perception/body_points', latched_qos())
        self.opening_pub = self.create_publisher(PointCloud2, 'perception/opening_points', sensor_data_qos())
        self.time_pub = self.create_publisher(Float32, '~/processing_ms', 10)
        self.status_pub = self.create_publisher(String, '~/status', 10)
        self.create_service(Trigger, '~/capture_body', self._on_capture_body)
        self.create_service(Trigger, '~/calibrate_garment', self._on_calibrate_garment)
        self.body_tracking = BodyTrackingPublisher(self, self.params, self.pipeline, self.body_pub)
        self.extra_cameras = ExtraCameraInputs(self, self.params['extra_cameras'], self.params['sync_tolerance_s'])

    # --- inputs ---------------------------------------------------------------------------------

    def _check_colours(self, parameters):
        """Refuse colour parameters that do not make an HSV range (the ranges are checked together)."""
        if not {parameter.name for parameter in parameters} & COLOUR_PARAMETER_NAMES:
            return SetParametersResult(successful=True)
        try:
            colour_overrides(dict(self.params, **{p.name: p.value for p in parameters}))
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _parameters_set(self, parameters):
        for parameter in parameters:
            self.params[parameter.name] = parameter.value
        self.report_error.period_s = self.params['error_log_period_s']
        if {parameter.name for parameter in parameters} & COLOUR_PARAMETER_NAMES:
            config = self.pipeline.config.with_garment(**colour_overrides(self.params))
            if config.garment != self.pipeline.config.garment:
                self.pipeline.config = config
                self._restart('garment colours changed')

    def _on_camera_info(self, msg):
        try:
            self.intrinsics = Intrinsics.from_any(camera_info_to_intrinsics(msg))
        except (ValueError, PerceptionError) as exc:
            self.intrinsics = None
            self._error('camera_info', f'CameraInfo rejected: {exc}')
            return
        self._waiting_since = None
        if self._waiting is not None:     # a frame came before the first CameraInfo: its turn now
            colour, depth = self._waiting
            self._waiting = None
            self._process_frame(colour, depth)

    def _on_camera_pose(self, msg):
        try:
            self.base_T_camera = pose_to_matrix(msg.pose)
        except ValueError as exc:
            self._error('camera_pose', f'/camera/pose rejected: {exc}')

    def _on_ee_poses(self, msg):
        if msg.header.frame_id != self.params['base_frame']:
            return self._error('ee_poses', f"/ee_poses in frame '{msg.header.frame_id}', expected "
                                           f"'{self.params['base_frame']}': no gripper anchors")
        try:
            positions = pose_array_positions(msg)
        except ValueError as exc:
            return self._error('ee_poses', f'/ee_poses rejected: {exc}')
        self.anchors.add(time_msg_to_ns(msg.header.stamp), positions)

    def _on_colour(self, msg):
        self._colour = msg
        self._process_if_paired()

    def _on_depth(self, msg):
        self._depth = msg
        self._process_if_paired()

    def _on_capture_body(self, request, response):
        self._restart('body capture requested')
        response.success, response.message = True, 'body is captured again from the next good frame'
        return response

    def _on_calibrate_garment(self, request, response):
        """Learn the garment's colours from the last frame (see the module docstring)."""
        response.success = False
        if self._last_frame is None:
            response.message = 'no camera frame processed yet: nothing to learn the garment colour from'
            return response
        rgb, depth, stamp_ns = self._last_frame
        grippers = self.anchors.in_camera(stamp_ns, self.base_T_camera)
        if grippers is None:
            response.message = 'the grippers are not known yet (need /ee_poses in the base frame and /camera/pose)'
            return response
        try:
            learned = self.pipeline.calibrate_garment(rgb, depth, self.intrinsics, grippers)
        except (CalibrationError, PerceptionError) as exc:
            response.message = f'garment colour not learned: {exc}'
            return response
        values = colour_parameter_values(self.pipeline.config.garment)
        results = self.set_parameters([   # a typed array: an empty list would otherwise be a byte array
            Parameter(name, Parameter.Type.INTEGER_ARRAY if isinstance(value, list) else Parameter.Type.INTEGER, value)
            for name, value in values.items()])
        if not all(result.successful for result in results):
            response.message = f'learned {learned.ranges} but the parameters refused them: ' + '; '.join(
                result.reason for result in results if not result.successful)
            return response
        self._restart('garment colours learned')
        response.success = True
        response.message = (f'learned {len(learned.ranges)} garment colour range(s) from {learned.samples} pixels '
                            f'around the grippers: ' + ', '.join(
                                f'H {lo[0]}-{hi[0]} S {lo[1]}-{hi[1]} V {lo[2]}-{hi[2]} ({100 * share:.0f} %)'
                                for (lo, hi), share in zip(learned.ranges, learned.shares)))
        return response

    def _restart(self, why):
        """Capture the body again from the next good frame and start the ordering afresh."""
        self.pipeline.body = self.body_capture_stamp_ns = self._capture_since_ns = None
        self.body_capture_views = {}
        self.pipeline.reset()
        self.anchors.forget_indices()
        self.body_published = False
        self.get_logger().info(f'{why}: the body is captured again from the next good frame')

    # --- one frame ----------------------------------------------------------------------------------

    def _process_if_paired(self):
        if self._colour is None or self._depth is None:
            return
        gap_s = abs(time_msg_to_ns(self._colour.header.stamp) - time_msg_to_ns(self._depth.header.stamp)) * 1e-9
        if gap_s > self.params['sync_tolerance_s']:
            return  # wait for the partner of the newer image; the older one is replaced when it arrives
        colour, depth = self._colour, self._depth
        self._colour = self._depth = None
        if self.intrinsics is None and self.params['camera_info_wait_s'] > 0:
            # Frames are held (the newest one) until the first CameraInfo comes, for camera_info_wait_s from
            # the first of them; after that they are processed, i.e. reported, like any frame without one.
            now = time.monotonic()
            self._waiting_since = now if self._waiting_since is None else self._waiting_since
            if now - self._waiting_since <= self.params['camera_info_wait_s']:
                self._waiting = (colour, depth)
                return
            self._waiting = None
        self._process_frame(colour, depth)

    def _process_frame(self, colour, depth):
        self.counts['frames'] += 1
        stamp_ns = time_msg_to_ns(colour.header.stamp)
        start = time.perf_counter()
        try:
            timings, source = self._process(colour, depth)
        except OpeningNotFound as exc:
            self._error(f'opening:{exc.reason}', f'opening not found: {exc}', exc.reason, stamp_ns)
        except CaptureWaiting as exc:   # not an error: the extra cameras start after the main one
            self.report_wait('capture_wait', str(exc))
            self._publish_status(None, None, stamp_ns, 'body_capture_waiting')
        except (ValueError, PerceptionError) as exc:
            self._error(type(exc).__name__ + str(exc)[:40], f'frame rejected: {exc}', type(exc).__name__, stamp_ns)
        except Exception as exc:  # a bug must not take the camera pipeline down; it is still reported
            self._error('unexpected' + type(exc).__name__, f'unexpected {type(exc).__name__} on a frame: {exc}',
                        'unexpected', stamp_ns)
        else:
            self.counts['published'] += 1
            self._publish_status(timings, source, stamp_ns)
        finally:
            self.time_pub.publish(Float32(data=float((time.perf_counter() - start) * 1e3)))

    def _process(self, colour_msg, depth_msg):
        if self.intrinsics is None:
            raise ValueError('no valid CameraInfo on /camera/color/camera_info received yet')
        base_T_camera = None
        if self.params['output_frame'] == 'base':
            if self.base_T_camera is None:
                raise ValueError('output_frame is base but no /camera/pose received yet')
            base_T_camera = self.base_T_camera
        rgb = colour_message_to_rgb(colour_msg)
        depth = depth_message_to_metres(depth_msg)
        stamp_ns = time_msg_to_ns(colour_msg.header.stamp)
        self._last_frame = (rgb, depth, stamp_ns)
        frame_id = self.params['base_frame'] if base_T_camera is not None else colour_msg.header.frame_id
        stamp = colour_msg.header.stamp
        if self.pipeline.body is None:
            self._capture_body(rgb, depth, stamp_ns)
            self.body_margin_m = clearance_margin(self.pipeline.body, self.pipeline.config.body)
            self.body_sample_gap_m = sample_gap(self.pipeline.body)
            self.body_capture_stamp_ns = stamp_ns
        self.body_tracking.on_frame(rgb, depth, self.intrinsics, colour_msg.header, base_T_camera)
        if not self.body_published and not self.body_tracking.active:   # as soon as captured, opening or not
            self.body_pub.publish(xyz_to_pointcloud2(self._in_output_frame(self.pipeline.body, base_T_camera),
                                                     frame_id, stamp))
            self.body_published = True
        extra = self.extra_cameras.band_points(self.pipeline, stamp_ns, self.base_T_camera,
                                               self.params['extra_camera_max_age_s'], self.anchors.in_camera)
        result = self.pipeline.process(rgb, depth, self.intrinsics,
                                       anchors=self.anchors.anchors(stamp_ns, self.base_T_camera),
                                       grippers=self.anchors.in_camera(stamp_ns, self.base_T_camera),
                                       extra_band_points=extra)
        self.anchors.choose_indices(result.opening, stamp_ns, self.base_T_camera)
        self.opening_pub.publish(xyz_to_pointcloud2(self._in_output_frame(result.opening, base_T_camera),
                                                    frame_id, stamp))
        return result.timings_ms, result.source

    def _capture_body(self, rgb, depth, stamp_ns):
        """The body from this frame; with body.carve_with_side_cameras (perception YAML), carved by the extra
        cameras' frames of the same moment (perception/body_views.py). Until every extra camera has one,
        frames are refused for at most body_capture_wait_s of frame stamps; a camera whose view disagrees with
        this one's (BodyViewConflict: a wrong pose) is left out. body_capture_views says which were used."""
        if not self.pipeline.config.body.carve_with_side_cameras:
            self.pipeline.capture_body(rgb, depth, self.intrinsics)
            return
        frames, missing = self.extra_cameras.body_frames(stamp_ns, self.base_T_camera,
                                                         self.params['extra_camera_max_age_s'])
        if missing:
            self._capture_since_ns = stamp_ns if self._capture_since_ns is None else self._capture_since_ns
            waited_s = (stamp_ns - self._capture_since_ns) * 1e-9
            if waited_s < self.params['body_capture_wait_s']:
                raise CaptureWaiting(f'body capture waits for the extra cameras ({waited_s:.2f} s so far): '
                                 + ', '.join(f'{name}: {problem}' for name, problem in missing.items()))
        self.body_capture_views = {name: f'not used: {problem}' for name, problem in missing.items()}
        while True:
            try:
                self.pipeline.capture_body(rgb, depth, self.intrinsics, side_frames=list(frames.values()))
                break
            except BodyViewConflict as exc:
                name = list(frames)[exc.index]
                self.body_capture_views[name] = f'not used: {exc}'
                self.get_logger().warning(f'body captured without {name}: {exc}')
                del frames[name]
        self.body_capture_views.update({name: 'used' for name in frames})

    @staticmethod
    def _in_output_frame(points, base_T_camera):
        points = np.asarray(points, dtype=np.float64)
        return (points if base_T_camera is None else transform_points(points, base_T_camera)).astype(np.float32)

    # --- reporting ----------------------------------------------------------------------------------

    def _error(self, key, message, reason=None, stamp_ns=None):
        self.counts['errors'] += 1
        self.last_error = message
        self.report_error(key, message)
        self._publish_status(None, None, stamp_ns, reason or key)

    def _publish_status(self, timings, source, stamp_ns=None, reason=None):
        """``stamp_ns``: the stamp of the frame this status describes (None: not about a frame)."""
        status = dict(self.counts, last_error=self.last_error, reason=reason, source=source, stamp_ns=stamp_ns,
                      body_clearance_margin_m=self.body_margin_m, body_sample_gap_m=self.body_sample_gap_m,
                      body_capture_stamp_ns=self.body_capture_stamp_ns,
                      extra_cameras=self.extra_cameras.status(), body_capture_views=self.body_capture_views,
                      timings_ms={k: round(v, 2) for k, v in (timings or {}).items()})
        self.status_pub.publish(String(data=json.dumps(status)))


class CaptureWaiting(Exception):
    """The body capture waits for the extra cameras' frames (the frame is not processed)."""


def _image_topic(base_topic, transport):
    """(message type, topic) of an image_transport transport: raw Images on the base topic, the others'
    CompressedImages on base_topic/<transport>."""
    return (Image, base_topic) if transport == 'raw' else (CompressedImage, f'{base_topic}/{transport}')


def main(args=None):
    return run_node(NODE_NAME, PerceptionNode, args)


if __name__ == '__main__':
    sys.exit(main())
