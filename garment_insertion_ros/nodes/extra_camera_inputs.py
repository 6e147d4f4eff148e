"""perception_node's cameras beside the body (``extra_cameras``): the band as they see it, for the ring centre
line where the main camera sees too little of the band (a scarf below the head's widest section, seen from
above). Each camera NAME gives ``NAME/color/image_raw`` (rgb8/bgr8), ``NAME/aligned_depth_to_color/image_raw``
(16UC1 mm or 32FC1 m), ``NAME/color/camera_info`` and ``NAME/pose`` (base_T_camera, latched), the topics of a
RealSense driver in namespace NAME plus the pose that stands in for tf2. For every main frame, each camera's
newest frame within ``max_age_s`` of it is segmented as the main frame is (``PerceptionPipeline.band_points``:
colour, depth gate from the grippers, mixed pixels left out) and moved into the main camera's frame. A camera
without a recent, valid frame is left out of that frame, with its reason in the status; it never holds up the
main camera. With ``body.carve_with_side_cameras`` the body capture also takes each camera's frame of the body
alone (``body_frames``), which carves the main camera's extended silhouette (``perception/body_views.py``)."""
import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image

from garment_insertion_ros.perception.errors import PerceptionError
from garment_insertion_ros.perception.geometry import Intrinsics, transform_points
from garment_insertion_ros.ros.camera_info import camera_info_to_intrinsics
from garment_insertion_ros.ros.compressed_image import colour_message_to_rgb, depth_message_to_metres
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.ros.poses import pose_to_matrix
from garment_insertion_ros.ros.qos import latched_qos, sensor_data_qos


class ExtraCamera:
    def __init__(self, node, name, sync_tolerance_s):
        self.name = name
        self.sync_tolerance_ns = int(sync_tolerance_s * 1e9)
        self.intrinsics = self.base_T_camera = None
        self.problem = 'no frame yet'       # why its last input could not be used (None: it could)
        self._camera_info_problem = 'no CameraInfo yet'    # kept until a valid one comes
        self._pose_problem = 'no pose yet'
        self._colour = self._depth = None
        self._frame = None                  # (stamp ns, colour msg, depth msg) of the newest paired frame
        self._band = None                   # (stamp ns, band points in this camera's frame) of that frame
        sensor = sensor_data_qos(depth=1)
        node.create_subscription(Image, f'{name}/color/image_raw', self._on_colour, sensor)
        node.create_subscription(Image, f'{name}/aligned_depth_to_color/image_raw', self._on_depth, sensor)
        node.create_subscription(CameraInfo, f'{name}/color/camera_info', self._on_camera_info, sensor_data_qos())
        node.create_subscription(PoseStamped, f'{name}/pose', self._on_pose, latched_qos())

    def _on_camera_info(self, msg):
        try:
            self.intrinsics, self._camera_info_problem = Intrinsics.from_any(camera_info_to_intrinsics(msg)), None
        except (ValueError, PerceptionError) as exc:
            self.intrinsics, self._camera_info_problem = None, f'CameraInfo rejected: {exc}'

    def _on_pose(self, msg):
        try:
            self.base_T_camera, self._pose_problem = pose_to_matrix(msg.pose), None
        except ValueError as exc:
            self.base_T_camera, self._pose_problem = None, f'pose rejected: {exc}'

    def _on_colour(self, msg):
        self._colour = msg
        self._pair()

    def _on_depth(self, msg):
        self._depth = msg
        self._pair()

    def _pair(self):
        if self._colour is None or self._depth is None:
            return
        stamp_ns = time_msg_to_ns(self._colour.header.stamp)
        if abs(stamp_ns - time_msg_to_ns(self._depth.header.stamp)) <= self.sync_tolerance_ns:
            self._frame = (stamp_ns, self._colour, self._depth)
            self._colour = self._depth = None

    def _usable_frame(self, stamp_ns, max_age_s):
        """(the newest paired frame, None) if it can be used with the main frame at ``stamp_ns``, else
        (None, why not)."""
        if self._frame is None or self.intrinsics is None or self.base_T_camera is None:
            return None, ('no frame yet' if self._frame is None else
                          self._camera_info_problem if self.intrinsics is None else self._pose_problem)
        age_s = abs(stamp_ns - self._frame[0]) * 1e-9
        if age_s > max_age_s:
            return None, f'its newest frame is {age_s:.2f} s from the main frame (max {max_age_s} s)'
        return self._frame, None

    def body_frame(self, stamp_ns, max_age_s):
        """((rgb, depth in metres, intrinsics, base_T_camera), None) for a body capture with the main frame at
        ``stamp_ns``, or (None, why not)."""
        frame, problem = self._usable_frame(stamp_ns, max_age_s)
        if frame is None:
            return None, problem
        try:
            rgb, metres = colour_message_to_rgb(frame[1]), depth_message_to_metres(frame[2])
        except (ValueError, PerceptionError) as exc:
            return None, f'frame rejected: {exc}'
        return (rgb, metres, self.intrinsics, self.base_T_camera), None

    def band_points(self, pipeline, stamp_ns, max_age_s, grippers_in_camera):
        """(band points in this camera's frame, base_T_camera), or None with ``problem`` saying why.
        ``grippers_in_camera(stamp_ns, base_T_camera)``: the grippers in this camera's frame at a stamp."""
        frame, self.problem = self._usable_frame(stamp_ns, max_age_s)
        if frame is None:
            return None
        frame_ns, colour, depth = self._frame
        if self._band is None or self._band[0] != frame_ns:
            try:
                rgb, metres = colour_message_to_rgb(colour), depth_message_to_metres(depth)
                grippers = grippers_in_camera(frame_ns, self.base_T_camera)
                self._band = (frame_ns, pipeline.band_points(rgb, metres, self.intrinsics, grippers))
            except (ValueError, PerceptionError) as exc:
                self.problem = f'frame rejected: {exc}'
                return None
        self.problem = None
        return self._band[1], self.base_T_camera


class ExtraCameraInputs:
    """Every extra camera of a perception_node; ``band_points`` pools what they see for one main frame."""

    def __init__(self, node, names, sync_tolerance_s):
        self.cameras = [ExtraCamera(node, name, sync_tolerance_s) for name in names]

    def band_points(self, pipeline, stamp_ns, base_T_main, max_age_s, grippers_in_camera):
        """(K,3) in the main camera's frame (None when no camera gave any) for the main frame at ``stamp_ns``."""
        if not self.cameras or base_T_main is None:
            return None
        main_T_base = np.linalg.inv(base_T_main)
        pooled = []
        for camera in self.cameras:
            seen = camera.band_points(pipeline, stamp_ns, max_age_s, grippers_in_camera)
            if seen is not None:
                points, base_T_camera = seen
                pooled.append(transform_points(points, main_T_base @ base_T_camera))
        return np.concatenate(pooled) if pooled else None

    def body_frames(self, stamp_ns, base_T_main, max_age_s):
        """({camera name: (rgb, depth, intrinsics, main_T_camera)}, {camera name: why not}): the cameras' frames
        for a body capture with the main frame at ``stamp_ns`` (``PerceptionPipeline.capture_body``'s side
        frames) and why the others have none."""
        frames, problems = {}, {}
        for camera in self.cameras:
            frame, problem = camera.body_frame(stamp_ns, max_age_s) if base_T_main is not None else \
                (None, 'no pose of the main camera yet')
            if frame is None:
                problems[camera.name] = problem
            else:
                frames[camera.name] = frame[:3] + (np.linalg.inv(base_T_main) @ frame[3],)
        return frames, problems

    def status(self):
        """{camera: 'used' or why it was not} for the last main frame."""
        return {camera.name: camera.problem or 'used' for camera in self.cameras}
