"""dynamics_node: serves the learned opening dynamics (ARGCN, paper Sec. IV) to the planner over ROS, and
monitors how well it predicts the executed actions.

Request/reply (layout in garment_insertion_ros/ros/prediction_msgs.py, matched by request id):
  /dynamics/request  std_msgs/Float32MultiArray  state + B candidate gripper targets (metres, base frame)
  /dynamics/reply    std_msgs/Float32MultiArray  B predicted openings (and the decode, predict and predict
                     CPU ms of this request), or an error block saying why not. The candidates are split over
                     this process and ``predict_workers - 1`` worker processes (dynamics/process_pool.py).
Monitoring of the executed action (subscribes /bimanual_target, the opening and body clouds, /ee_poses):
  /dynamics_node/executed_prediction  sensor_msgs/PointCloud2  the opening predicted for each published target
  /dynamics_node/prediction_error     std_msgs/Float32  mean distance (m) between that prediction and the first
                                 opening observed after the grippers arrived (points matched by order)
  /dynamics_node/status               std_msgs/String JSON {checkpoint, model, loaded, error, native_attention
                                 (the compiled attention kernel is in use), requests, failed,
                                 last_predict_ms, last_batch, last_parts (processes it
                                 was split over), workers (running), last_prediction_error_m}
A missing or mismatched checkpoint does not stop the node: every request gets an error reply naming the
problem (so the planner holds and says why), until the ``checkpoint`` parameter names a loadable file.
"""
import json
import os
import sys
import time

import numpy as np
import torch
from geometry_msgs.msg import PoseArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float32, Float32MultiArray, String

from garment_insertion_ros.dynamics.checkpoint import CheckpointError
from garment_insertion_ros.dynamics.process_pool import PredictorProcesses, WorkerError
from garment_insertion_ros.dynamics.predictor import Predictor
from garment_insertion_ros.control.watchdog import RateLimitedLogger, StepGate
from garment_insertion_ros.ros import prediction_msgs
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.nodes.dynamics_parameters import PARAMETERS, checkpoint_path
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.ros.params import declare_parameters
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz, xyz_to_pointcloud2
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from garment_insertion_ros.ros.poses import pose_array_positions

NODE_NAME = 'dynamics_node'
class DynamicsNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMETERS)
        torch.set_num_threads(self.params['torch_threads'])
        self._pool = None   # PredictorProcesses of the loaded checkpoint, when predict_workers > 1
        self.report_error = RateLimitedLogger(self.get_logger().error, self.params['error_log_period_s'])
        self.model_error = None
        # opening scale -> Predictor of this process: the model works in units of the opening radius
        self._predictors = {}
        self._payload_path = None
        self._load(self.params['checkpoint'])
        self._start_workers()
        # Loading is checked before a new checkpoint is accepted (after the range checks of params.py).
        self.add_on_set_parameters_callback(self._check_checkpoint_parameter)
        self.add_post_set_parameters_callback(self._parameters_set)
        self.counts = {'requests': 0, 'failed': 0}
        self.last = {'predict_ms': None, 'batch': None, 'parts': None, 'prediction_error_m': None}
        self.last_request_scale = None

        self.opening = self.body = self.grippers = None
        self.opening_stamp_s = None
        self.gate = StepGate(self.params['arrival_tolerance'])
        self.pending_prediction = None

        self.reply_pub = self.create_publisher(Float32MultiArray, 'dynamics/reply', command_qos())
        self.create_subscription(Float32MultiArray, 'dynamics/request', self._on_request, command_qos())
        self.executed_pub = self.create_publisher(PointCloud2, '~/executed_prediction', 10)
        self.error_pub = self.create_publisher(Float32, '~/prediction_error', 10)
        self.status_pub = self.create_publisher(String, '~/status', latched_qos())
        self.create_subscription(PoseArray, 'bimanual_target', self._on_target, command_qos())
        self.create_subscription(PoseArray, 'ee_poses', self._on_ee_poses, sensor_data_qos())
        self.create_subscription(PointCloud2, self.params['opening_topic'], self._on_opening, sensor_data_qos())
        self.create_subscription(PointCloud2, self.params['body_topic'], self._on_body, latched_qos())
        self.create_timer(1.0, self._publish_status)

    # --- model --------------------------------------------------------------------------------------

    def _load(self, checkpoint):
        path = checkpoint_path(checkpoint)
        try:
            self._predictors = {1.0: Predictor.from_checkpoint(str(path), native=self._native())}
        except CheckpointError as exc:
            self._predictors = {}
            self.model_error = str(exc)
            self.get_logger().error(f'{exc}; every request is answered with this error until the '
                                    f"'checkpoint' parameter names a loadable file")
        else:
            self.model_error = None
            self.get_logger().info(f'loaded {path} ({self._predictors[1.0].model_name})')
        self._payload_path = path

    def _predictor(self, scale):
        if scale not in self._predictors:
            base = self._predictors[1.0]
            self._predictors[scale] = base.with_scale(scale)
        return self._predictors[scale]

    def _native(self):
        """Predictor's ``native``: the kernel when built, unless the parameter turns it off."""
        return None if self.params['native_attention'] else False

    def _start_workers(self):
        """(Re)start the worker processes for the loaded checkpoint; without them the node still works."""
        self._stop_workers()
        if self.params['predict_workers'] < 2 or self.model_error:
            return
        try:
            self._pool = PredictorProcesses(self._payload_path, self.params['predict_workers'] - 1,
                                            native=self._native())
        except WorkerError as exc:
            self.get_logger().error(f'{exc}; predicting in this process only')

    def _stop_workers(self):
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def _check_checkpoint_parameter(self, parameters):
        for parameter in parameters:
            if parameter.name == 'checkpoint':
                path = checkpoint_path(parameter.value)
                try:
                    Predictor.from_checkpoint(str(path), native=self._native())
                except CheckpointError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _parameters_set(self, parameters):
        for parameter in parameters:
            self.params[parameter.name] = parameter.value
            if parameter.name == 'checkpoint':
                self._load(parameter.value)
                self._start_workers()
        self.report_error.period_s = self.params['error_log_period_s']
        self.gate.arrival_tolerance_m = self.params['arrival_tolerance']
        self._publish_status()

    # --- batched requests from the planner ------------------------------------------------------------

    def _predict(self, request):
        """All candidates of ``request``, split in contiguous parts over this process (the first part) and
        the worker processes; the parts are concatenated in order, so the reply is the same. A failed
        worker's part is computed here, and the node goes on without workers."""
        batch = len(request.targets)
        max_load = self.params['split_max_load']
        if self._pool is None or (max_load > 0 and os.getloadavg()[0] >= max_load):
            parts = 1
        else:
            parts = max(1, min(len(self._pool) + 1, batch // self.params['min_candidates_per_worker']))
        self.last['parts'] = parts
        state = (request.opening, request.body, request.grippers)
        local = self._predictor(request.scale)
        if parts == 1:
            return local.predict(*state, request.targets)
        bounds = np.linspace(0, batch, parts + 1).round().astype(int)
        pieces = list(zip(bounds[:-1], bounds[1:]))
        submitted = []
        try:
            for worker, (a, b) in enumerate(pieces[1:]):
                self._pool.submit(worker, request.scale, *state, request.targets[a:b])
                submitted.append(worker)
        except WorkerError as exc:
            self._give_up_workers(exc)
        first = local.predict(*state, request.targets[:bounds[1]])
        results = [first]
        for worker, (a, b) in enumerate(pieces[1:]):
            part = None
            if self._pool is not None and worker in submitted:
                try:
                    part = self._pool.result(worker, self.params['worker_timeout_s'])
                except WorkerError as exc:
                    self._give_up_workers(exc)
            results.append(local.predict(*state, request.targets[a:b]) if part is None else part)
        return np.concatenate(results)

    def _give_up_workers(self, error):
        self.report_error('workers', f'{error}; predicting in this process only from now on '
                                     '(restart the node to get the workers back)')
        self._stop_workers()

    def _on_request(self, msg):
        received = time.perf_counter()
        self.counts['requests'] += 1
        ids = prediction_msgs.ids_of(msg)
        client_id, request_id = ids if ids is not None else (0, None)
        try:
            request = prediction_msgs.decode_request(msg)
            if self.model_error:
                raise ValueError(self.model_error)
            if len(request.targets) > self.params['max_batch']:
                raise ValueError(f'{len(request.targets)} candidates exceed max_batch {self.params["max_batch"]}')
            self.last_request_scale = request.scale
            start, start_cpu = time.perf_counter(), time.process_time()
            predictions = self._predict(request)
            predict_ms = (time.perf_counter() - start) * 1e3
            predict_cpu_ms = (time.process_time() - start_cpu) * 1e3  # all threads: the work, whatever the load
            self.last.update(predict_ms=predict_ms, batch=len(request.targets))
            if not np.isfinite(predictions).all():
                raise ValueError('the model predicted NaN/inf for this state')
            reply = prediction_msgs.encode_reply(request.request_id, predictions,
                                                 server_ms=((start - received) * 1e3, predict_ms, predict_cpu_ms),
                                                 client_id=request.client_id)
        except Exception as exc:  # a bad request (or a model failure) gets an error reply, never a crash
            self.counts['failed'] += 1
            self.report_error(f'request:{type(exc).__name__}', f'prediction request {request_id} failed: {exc}')
            if request_id is None:
                return  # nothing to match a reply to
            reply = prediction_msgs.encode_error_reply(request_id, exc, client_id)
        self.reply_pub.publish(reply)

    # --- monitoring the executed action ------------------------------------------------------------

    def _on_ee_poses(self, msg):
        try:
            self.grippers = pose_array_positions(msg)
        except ValueError as exc:
            self.report_error('ee_poses', f'/ee_poses rejected: {exc}')

    def _on_body(self, msg):
        try:
            self.body = pointcloud2_to_xyz(msg, skip_nans=True)
        except ValueError as exc:
            self.report_error('body', f'body cloud rejected: {exc}')

    def _on_opening(self, msg):
        try:
            opening = pointcloud2_to_xyz(msg)
        except ValueError as exc:
            self.report_error('opening', f'opening cloud rejected: {exc}')
            return
        if opening.size == 0 or not np.isfinite(opening).all():
            self.report_error('opening', 'opening cloud is empty or holds NaN/inf')
            return
        self.opening, self.opening_stamp_s = opening, time_msg_to_ns(msg.header.stamp) * 1e-9
        now_s = self._now_s()
        if self.pending_prediction is not None and self.gate.ready(self.grippers, self.opening_stamp_s, now_s):
            predicted = self.pending_prediction
            self.pending_prediction = None
            self.gate.clear()
            if predicted.shape == opening.shape:
                error = float(np.linalg.norm(predicted - opening, axis=1).mean())
                self.last['prediction_error_m'] = error
                self.error_pub.publish(Float32(data=error))
                self._publish_status()

    def _on_target(self, msg):
        try:
            targets = pose_array_positions(msg)
        except ValueError as exc:
            self.report_error('target', f'/bimanual_target not monitored: {exc}')
            return
        if self.model_error or self.opening is None or self.body is None or self.grippers is None:
            return  # nothing to predict from yet
        try:
            scale = self._monitor_scale()
            predicted = self._predictor(scale).predict(self.opening, self.body, self.grippers, targets[None])[0]
        except Exception as exc:
            self.report_error('executed', f'prediction of the executed action failed: {exc}')
            return
        self.pending_prediction = predicted
        self.gate.commanded(targets, self._now_s())
        self.executed_pub.publish(xyz_to_pointcloud2(predicted.astype(np.float32), msg.header.frame_id or 'base',
                                                     msg.header.stamp))

    def _monitor_scale(self):
        """The scale of the planner's requests; with an in-process planner (no requests) the observed
        opening's mean radius, which is the scale by definition up to the cloth's deformation."""
        if self.last_request_scale is not None:
            return self.last_request_scale
        return float(np.linalg.norm(self.opening - self.opening.mean(axis=0), axis=1).mean())

    # --- status ---------------------------------------------------------------------------------------

    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _publish_status(self):
        predictor = next(iter(self._predictors.values()), None)
        model = predictor.model_name if predictor else None
        native = bool(predictor and predictor.fast is not None and predictor.fast.native)
        status = dict(self.counts, checkpoint=str(self._payload_path), model=model,
                      loaded=self.model_error is None, error=self.model_error, native_attention=native,
                      workers=0 if self._pool is None else len(self._pool),
                      **{f'last_{k}': v for k, v in self.last.items()})
        self.status_pub.publish(String(data=json.dumps(status)))

    def destroy_node(self):
        self._stop_workers()
        super().destroy_node()


def main(args=None):
    return run_node(NODE_NAME, DynamicsNode, args)


if __name__ == '__main__':
    sys.exit(main())
