"""mpc_node: the insertion planner (paper Sec. VI) between perception, dynamics and the robot.

The node converts messages, declares parameters and publishes; the cycle itself is the core's
(control/planner.py: watchdogs, lock-step with the robot, then control/episode.py's rules, the same the
closed-loop evaluation applies, with the body's motion from control/motion.py). Every cycle runs at
``control_rate_hz`` and at once when a new opening arrives, and publishes a heartbeat on /robot/heartbeat
for the robot's dead-man. A target goes out on /bimanual_target only when the command guard accepted it;
any watchdog reason, a guard refusal, a missing dynamics reply or a moving body makes it hold (no new
motion, the reason in /mpc_node/status) and it resumes by itself. An e-stop (topic or service) sends a halt on
/robot/halt at once, never guard-checked, and again every cycle until /robot/motion_status reports the
robot halted; only /mpc_node/restart resumes. E-stop and restart bump an episode counter that a target must
still match when it is published, so nothing planned before them goes out. A decision that fails for want
of a dynamics reply leaves the controller's random state as it was, so the retry samples the same
candidates: with the lock-step and the controller seeded on reset, the same seed gives the same decisions
whatever the timing of the processes.

Subscribes: /perception/opening_points, /perception/body_points (latched), /perception_node/status (its
body_clearance_margin_m, how far the perceived body may be off, is added to the guard's clearance, its
body_sample_gap_m part composed at right angles (control/guard.py); its frames refused in a row can end the
episode as perception_lost) (or
/sim/opening_points, /sim/body_points with observation_source=ground_truth), /ee_poses (geometry_msgs/PoseArray
[left, right]),
/robot/motion_status (std_msgs/String JSON, latched: the lock-step and the halt's confirmation), /robot/command_status
(std_msgs/String JSON; with wait_for_robot_settled: a refusal of the target the planner waits on makes it
hold and plan again from the unchanged state, and evaluation.max_consecutive_holds refusals in a row end the
episode as 'robot_refused'; a target that neither reports within command_ack_timeout_s ends it as
'robot_unresponsive'), /emergency_stop (std_msgs/Bool, True stops; reliable or best-effort publishers), /dynamics/reply.
Publishes: /bimanual_target (geometry_msgs/PoseArray [left, right], frame base, stamped with the camera
frame the target was planned from), /robot/halt (std_msgs/String, the reason), /robot/heartbeat
(std_msgs/Header), /dynamics/request,
/mpc_node/markers (visualization_msgs/MarkerArray), /mpc_node/status (std_msgs/String JSON).
Services: /mpc_node/emergency_stop, /mpc_node/restart (std_srvs/Trigger; the new episode is planned from openings
received after the restart, not from a frame taken before it).
"""
import dataclasses
import json
import sys
import threading

import numpy as np
import rclpy
from geometry_msgs.msg import PoseArray
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Bool, Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.factory import make_controller
from garment_insertion_ros.control.planner import PlannerInputs, PlanningCycle, latency_stages
from garment_insertion_ros.control.stop_state import PlannerStops
from garment_insertion_ros.control.watchdog import RateLimitedLogger, finite_reason
from garment_insertion_ros.dynamics.checkpoint import CheckpointError
from garment_insertion_ros.nodes import mpc_markers
from garment_insertion_ros.nodes.mpc_parameters import LIVE_PARAMETERS, PARAMETERS, planner_limits
from garment_insertion_ros.nodes.remote_predictor import DynamicsUnavailable, RecordingPredictor, RemotePredictor
from garment_insertion_ros.control.task_parameters import task_from_parameters
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.nodes.stop_inputs import subscribe_stop_input
from garment_insertion_ros.ros.params import declare_parameters
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from garment_insertion_ros.ros.poses import pose_array_positions, target_pose_array

NODE_NAME = 'mpc_node'
class MpcNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMETERS)
        self.add_post_set_parameters_callback(self._parameters_set)
        self.report_error = RateLimitedLogger(self.get_logger().error, self.params['error_log_period_s'])
        self.report_hold = RateLimitedLogger(self.get_logger().warning, self.params['error_log_period_s'])

        candidates = self.params['n_candidates']
        overrides = {name: {'n_candidates': candidates} for name in ('mpc', 'mpc_centroid')} if candidates else None
        self.config = load_control_config(self.params['control_config'] or None, overrides)
        self.task = task_from_parameters(self.params)
        replies = MutuallyExclusiveCallbackGroup()  # replies must be served while the planner waits
        if self.params['dynamics'] == 'remote':
            predictor = RemotePredictor(self, self.task.scale, self.params['dynamics_timeout_s'], replies)
        else:
            predictor = self._in_process_predictor()
        self.predictor = RecordingPredictor(predictor)
        controller = make_controller(self.params['controller'], self.task, self.config, self.predictor)
        self.planner = PlanningCycle(self.task, self.config, controller, planner_limits(self.params),
                                     lock_step=self.params['wait_for_robot_settled'], seed=self.params['seed'],
                                     retry_errors=(DynamicsUnavailable,),
                                     perceived=self.params['observation_source'] == 'perception')

        self.inputs = PlannerInputs()
        self.orientations = None   # of the newest gripper poses: targets keep them (the task is positional)
        self._inputs_lock = threading.Lock()
        self.stops = PlannerStops()
        self.status = {}
        self._status_lock = threading.Lock()

        source = self.params['observation_source']
        prefix = 'perception' if source == 'perception' else 'sim'
        # depth 1: only the newest opening matters; one queued behind it would only be planned from late
        self.create_subscription(PointCloud2, f'{prefix}/opening_points', self._on_opening, sensor_data_qos(depth=1))
        self.create_subscription(PointCloud2, f'{prefix}/body_points', self._on_body,
                                 latched_qos() if source == 'perception' else sensor_data_qos())
        self.create_subscription(PoseArray, 'ee_poses', self._on_ee_poses, sensor_data_qos())
        if source == 'perception':   # how far the perceived body may be off: added to the guard's clearance
            self.create_subscription(String, 'perception_node/status', self._on_perception_status, 10)
        # the motion status also confirms that a halt arrived, so it is read with or without the lock-step
        self.create_subscription(String, 'robot/motion_status', self._on_robot_motion, latched_qos(depth=10))
        if self.params['wait_for_robot_settled']:
            self.create_subscription(String, 'robot/command_status', self._on_robot_command, 10)
        subscribe_stop_input(self, Bool, 'emergency_stop', self._on_estop_topic)
        self.create_service(Trigger, '~/emergency_stop', self._on_estop_service)
        self.create_service(Trigger, '~/restart', self._on_restart)
        self.target_pub = self.create_publisher(PoseArray, 'bimanual_target', command_qos())
        self.halt_pub = self.create_publisher(String, 'robot/halt', command_qos())
        self.heartbeat_pub = self.create_publisher(Header, 'robot/heartbeat', command_qos())
        self.marker_pub = self.create_publisher(MarkerArray, '~/markers', 10)
        self.status_pub = self.create_publisher(String, '~/status', 10)

        self._wake = threading.Event()
        self._running = True
        self._planner = threading.Thread(target=self._planner_loop, name='mpc-planner', daemon=True)
        self._planner.start()

    def _in_process_predictor(self):
        import torch

        from garment_insertion_ros.dynamics.predictor import Predictor
        from garment_insertion_ros.nodes.dynamics_parameters import checkpoint_path
        torch.set_num_threads(1)  # see dynamics_node's torch_threads: more threads are slower here
        return Predictor.from_checkpoint(str(checkpoint_path(self.params['checkpoint'])), scale=self.task.scale)

    def _parameters_set(self, parameters):
        for parameter in parameters:
            self.params[parameter.name] = parameter.value
            if parameter.name not in LIVE_PARAMETERS:
                self.get_logger().warning(f"'{parameter.name}' takes effect after a node restart")
        self.report_error.period_s = self.report_hold.period_s = self.params['error_log_period_s']
        limits = planner_limits(self.params)
        self.planner.limits = limits
        self.planner.gate.arrival_tolerance_m = limits.arrival_tolerance
        self.planner.gate.settle_time_s = limits.settle_time_s
        remote = getattr(self.predictor.predictor, 'timeout_s', None)
        if remote is not None:
            self.predictor.predictor.timeout_s = self.params['dynamics_timeout_s']

    # --- inputs (executor thread) -----------------------------------------------------------------------

    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _cloud(self, msg, what):
        if msg.header.frame_id != self.params['base_frame']:
            raise ValueError(f"{what} cloud is in frame '{msg.header.frame_id}', expected "
                             f"'{self.params['base_frame']}' (set perception_node output_frame:=base)")
        points = pointcloud2_to_xyz(msg)
        reason = finite_reason(f'{what} cloud', points)
        if reason:
            raise ValueError(reason)
        return points.astype(np.float64)

    def _store(self, **values):
        with self._inputs_lock:
            for name, value in values.items():
                setattr(self.inputs, name, value)

    def _on_opening(self, msg):
        try:
            opening = self._cloud(msg, 'opening')
        except ValueError as exc:
            self.report_error('opening', f'opening rejected: {exc}')
            return
        self._store(opening=opening, opening_stamp_ns=time_msg_to_ns(msg.header.stamp), opening_received_s=self._now_s())
        self._wake.set()

    def _on_body(self, msg):
        try:
            body = self._cloud(msg, 'body')
        except ValueError as exc:
            self.report_error('body', f'body rejected: {exc}')
            return
        self._store(body=body, body_stamp_ns=time_msg_to_ns(msg.header.stamp), body_received_s=self._now_s())

    def _on_ee_poses(self, msg):
        try:
            positions = pose_array_positions(msg)
        except ValueError as exc:
            self.report_error('ee_poses', f'/ee_poses rejected: {exc}')
            return
        with self._inputs_lock:
            self.orientations = [p.orientation for p in msg.poses]
        self._store(grippers=positions, grippers_received_s=self._now_s(),
                    grippers_stamp_ns=time_msg_to_ns(msg.header.stamp))

    def _on_perception_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(status, dict):
            with self._inputs_lock:
                self.inputs.note_perception_status(status)

    def _on_robot_motion(self, msg):
        self._store_robot_json(msg, 'robot/motion_status', 'robot_motion')

    def _on_robot_command(self, msg):
        self._store_robot_json(msg, 'robot/command_status', 'robot_command')

    def _store_robot_json(self, msg, topic, field):
        """The robot's JSON status message into ``inputs.<field>``, then wake the planner (the robot may have
        settled or refused the target it waits on); a malformed one is reported and dropped."""
        try:
            value = json.loads(msg.data)
            if not isinstance(value, dict):
                raise ValueError('not a JSON object')
        except ValueError as exc:
            self.report_error(topic.rsplit('/', 1)[-1], f'{topic} rejected: {exc}')
            return
        self._store(**{field: value})
        self._wake.set()

    # --- e-stop and restart -----------------------------------------------------------------------------

    def _emergency_stop(self, why):
        if self.stops.estop(why):   # from here on no target of this episode can be published
            self.get_logger().error(f'EMERGENCY STOP: {why}; robot halted, restart resumes')
        self._send_halt(why)   # at once; the planner thread repeats it until the robot reports halted
        self._publish_status('estopped', why)

    def _send_halt(self, why):
        """Ask the robot to stop where it is. Never guard-checked: a stop must reach the robot from any state
        (a gripper inside the clearance distance or outside the workspace included)."""
        self.halt_pub.publish(String(data=why))
        self.stops.halt_sent()

    def _on_estop_topic(self, msg):
        self.stops.asserted = bool(msg.data)
        if msg.data:
            self._emergency_stop('e-stop asserted on emergency_stop')

    def _on_estop_service(self, request, response):
        self._emergency_stop('e-stop requested on mpc_node/emergency_stop')
        response.success, response.message = True, 'stopped; call mpc_node/restart to resume'
        return response

    def _on_restart(self, request, response):
        response.success, response.message = self.stops.restart()
        if response.success:
            self.get_logger().info('restarted: new episode from the current state')
            self._wake.set()
        return response

    # --- the planning cycle (planner thread) -------------------------------------------------------------

    def _planner_loop(self):
        while self._running and rclpy.ok(context=self.context):
            self._wake.wait(1.0 / self.params['control_rate_hz'])
            self._wake.clear()
            if not rclpy.ok(context=self.context):
                break
            try:
                self.heartbeat_pub.publish(Header(stamp=self.get_clock().now().to_msg(), frame_id=self.get_name()))
                self._cycle()
            except Exception as exc:  # a bug must not leave the robot with a silent planner
                if not rclpy.ok(context=self.context):
                    break  # shutting down: publishing on the closed context fails
                self.report_error(f'cycle:{type(exc).__name__}', f'planning cycle failed: {type(exc).__name__}: {exc}')
                self._publish_status('holding', f'internal error: {exc}')

    def stop(self):
        self._running = False
        self._wake.set()
        self._planner.join(timeout=5.0)

    def _snapshot(self):
        with self._inputs_lock:
            return dataclasses.replace(self.inputs), self.orientations

    def _cycle(self):
        if self.stops.estopped:
            self.planner.stop_motion()
            with self._inputs_lock:
                motion = self.inputs.robot_motion
            if self.stops.halt_needed(motion):
                self._send_halt(self.stops.reason)
            return self._publish_status('estopped', self.stops.reason)
        restart, episode_id = self.stops.begin_cycle()   # a target of this cycle goes out only in this episode
        if restart:
            self.planner.restart(self._now_s())
        now = self._now_s()
        inputs, orientations = self._snapshot()
        no_robot = [] if self.target_pub.get_subscription_count() else \
            ['no robot subscribed to /bimanual_target yet']   # a target now would be lost (volatile QoS)
        result = self.planner.cycle(inputs, now, no_robot)
        with self._status_lock:
            self.status.update(result.status)
        if result.state == 'done':
            if result.status.get('end_reason'):
                self.get_logger().info(f'episode ended after {self.planner.step} decisions: '
                                       f"{result.status['result']} ({result.status['end_reason']})")
            return self._publish_status('done', result.reason)
        if result.targets is None:
            if result.state == 'holding':
                self.report_hold(result.reason.split(':')[0], f'holding: {result.reason}')
            return self._publish_status(result.state, result.reason)
        if not self._publish_target(result, orientations, now, episode_id):
            return self._publish_status('estopped' if self.stops.estopped else 'holding',
                                        self.stops.reason or 'the episode restarted while this target was planned')
        self._report_decision(result, inputs, now)
        self._publish_status('moving', result.reason)

    def _publish_target(self, result, orientations, now, episode_id):
        """Publish unless an e-stop or a restart came after the cycle that planned the target began."""
        with self.stops.publishing(episode_id) as allowed:
            if not allowed:
                return False
            # stamped with the camera frame it was planned from: the robot refuses a target too old by it
            self.target_pub.publish(target_pose_array(self.params['base_frame'], result.stamp_ns, result.targets,
                                                      orientations))
            self.planner.published(result, now)
        return True

    def _report_decision(self, result, inputs, cycle_start):
        decision = result.decision
        if decision is None:   # a back-out move for a withdrawing body
            return
        timings = {k: round(v, 2) for k, v in decision.info.get('timings', {}).items()}
        stamp = result.stamp_ns * 1e-9
        frame_to_target_ms = (self._now_s() - stamp) * 1e3
        stages = latency_stages(stamp, inputs.opening_received_s, cycle_start, frame_to_target_ms, timings,
                                getattr(self.predictor.predictor, 'last_timings_ms', {}))
        with self._status_lock:
            self.status.update(cost=decision.info.get('cost'),
                               frame_to_target_ms=round(frame_to_target_ms, 2), controller_ms=timings,
                               dynamics_round_trip_ms=getattr(self.predictor.predictor, 'last_round_trip_ms', None),
                               stages_ms=stages)
        self.marker_pub.publish(mpc_markers.planner_markers(
            self.params['base_frame'], self.get_clock().now().to_msg(), self.task,
            candidates=self.predictor.last_targets, chosen_target=result.targets,
            chosen_prediction=decision.info.get('predicted_opening')))

    def _publish_status(self, state, reason):
        planner = self.planner
        with self._status_lock:  # the planner thread and the e-stop callbacks both report
            self.status.update(state=state, hold_reason=reason, step=planner.counts['published'],
                               decisions=planner.step, result=planner.result, controller=self.params['controller'],
                               dynamics=self.params['dynamics'], scenario=self.params['scenario'],
                               estop=self.stops.estopped, halts_sent=self.stops.halts_sent, **planner.counts)
            text = json.dumps(self.status, default=float)
        self.status_pub.publish(String(data=text))


def main(args=None):
    # One executor thread serves every callback, the dynamics replies included, while the planner thread
    # blocks on them; a MultiThreadedExecutor only added rclpy's thread-pool hand-over to each callback.
    return run_node(NODE_NAME, MpcNode, args,
                    expected_errors=(CheckpointError, ValueError, FileNotFoundError))


if __name__ == '__main__':
    sys.exit(main())
