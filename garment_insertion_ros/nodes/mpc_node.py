"""mpc_node: the insertion planner (paper Sec. VI) between perception, dynamics and the robot.

Each cycle (``control_rate_hz``, and right away when a new opening arrives): check the watchdogs -> wait
until the robot has executed the last command and come to rest, and an opening and gripper poses stamped
after that came in (``wait_for_robot_settled``: the robot's /robot/motion_status says when it settled;
otherwise: the grippers reached the command and a frame ``settle_time_s`` later came in) -> build the
Observation from inputs that are all present (opening, body, gripper poses) -> ask
the controller (``mpc``, ``mpc_centroid`` or ``visual_feedback``) -> pass the target through the
CommandGuard -> publish it on /bimanual_target only if the guard accepts. Any watchdog reason, a guard
refusal, a missing dynamics reply or an e-stop makes it hold: it publishes no new motion and says why in
/mpc/status; it resumes by itself once the inputs are healthy again (after an e-stop only /mpc/restart
resumes). An e-stop (topic or service) also sends a halt to the robot on /robot/halt at once, never
guard-checked, and again every cycle until /robot/motion_status reports the robot halted. Every cycle
publishes a heartbeat on /robot/heartbeat for the robot's dead-man. Restart and e-stop bump an episode
counter that a target must still match when it is published, so nothing planned before them goes out. A decision that fails for want of a dynamics reply leaves the controller's random state as it
was, so the retry samples the same candidates: with the lock-step and the controller seeded on reset, the
same seed gives the same decisions whatever the timing of the processes.

Subscribes: /perception/opening_points, /perception/body_points (latched) (or /sim/opening_points,
/sim/body_points with observation_source=ground_truth), /ee_poses (geometry_msgs/PoseArray [left, right]),
/robot/motion_status (std_msgs/String JSON, latched; with wait_for_robot_settled), /robot/command_status
(std_msgs/String JSON; with wait_for_robot_settled: a refusal of the target the planner waits on makes it
hold and plan again from the unchanged state, and evaluation.max_consecutive_holds refusals in a row end the
episode as 'robot_refused'), /emergency_stop (std_msgs/Bool, True stops), /dynamics/reply.
Publishes: /bimanual_target (geometry_msgs/PoseArray [left, right], frame base, stamped with the camera
frame the target was planned from), /robot/halt (std_msgs/String, the reason), /robot/heartbeat
(std_msgs/Header), /dynamics/request,
/mpc/markers (visualization_msgs/MarkerArray), /mpc/status (std_msgs/String JSON).
Services: /mpc/emergency_stop, /mpc/restart (std_srvs/Trigger; the new episode is planned from openings
received after the restart, not from a frame taken before it).
"""
import json
import sys
import threading

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseArray
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Bool, Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.context import task_safety_limits
from garment_insertion_ros.control.guard import CommandGuard
from garment_insertion_ros.control.interface import CONTROLLER_NAMES, Observation, make_controller
from garment_insertion_ros.control.success import SuccessRule
from garment_insertion_ros.dynamics.checkpoint import CheckpointError
from garment_insertion_ros.nodes import mpc_markers
from garment_insertion_ros.nodes.remote_predictor import DynamicsUnavailable, RecordingPredictor, RemotePredictor
from garment_insertion_ros.nodes.scenario_task import TASK_PARAMETER_DOCS, task_from_parameters
from garment_insertion_ros.control.watchdog import (RateLimitedLogger, SettledGate, StepGate, finite_reason,
                                                  staleness_reason, tracking_reason)
from garment_insertion_ros.ros.header import time_msg_to_ns
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.ros.params import ParamSpec, declare_parameters
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from garment_insertion_ros.ros.poses import pose_array_positions

NODE_NAME = 'mpc_node'
PARAMETERS = (
    ParamSpec('scenario', 'scarf_head', 'scene whose task (body axis, target depth, scale, step budget) is '
              'planned for; config/scenes/<name>.yaml'),
    ParamSpec('scene_origin_in_base', [], 'where the scenario sits in the base frame: the same value as the '
              "fake_robot_node's parameter; empty = its default placement", list_type='double'),
    ParamSpec('axis_origin', [], TASK_PARAMETER_DOCS['axis_origin'], list_type='double'),
    ParamSpec('axis_direction', [0.0, 0.0, -1.0], TASK_PARAMETER_DOCS['axis_direction'], list_type='double'),
    ParamSpec('target_depth', 0.1, TASK_PARAMETER_DOCS['target_depth'], min=0.0, max=5.0),
    ParamSpec('scale', 0.1, TASK_PARAMETER_DOCS['scale'], min=0.001, max=5.0),
    ParamSpec('step_budget', 0, TASK_PARAMETER_DOCS['step_budget'], min=0, max=100000),
    ParamSpec('controller', 'mpc', 'mpc (the paper), mpc_centroid or visual_feedback (Sec. VII-B baselines)',
              choices=CONTROLLER_NAMES),
    ParamSpec('dynamics', 'remote', 'remote: ask the dynamics_node; in_process: load the model here',
              choices=('remote', 'in_process')),
    ParamSpec('checkpoint', '', 'checkpoint for dynamics=in_process; empty = the shipped one'),
    ParamSpec('control_config', '', 'controller, guard and success YAML (n_candidates, delta, cost weights, '
              'clearance, workspace, ...; lengths in opening radii); empty = the shipped config/control.yaml',
              read_only=True),
    ParamSpec('n_candidates', 128, 'candidate actions per MPC decision, for mpc and mpc_centroid; 0 = the '
              "control config's (512, chosen for success in closed-loop evaluation). 128 keeps the "
              'frame-to-target latency at camera rate on a 2-core machine', min=0, max=4096, read_only=True),
    ParamSpec('observation_source', 'perception', 'perception (/perception/*) or ground_truth (/sim/*)',
              choices=('perception', 'ground_truth')),
    ParamSpec('base_frame', 'base', 'frame of the clouds, poses and published targets'),
    ParamSpec('control_rate_hz', 10.0, 'watchdog and planning cycle rate', min=0.5, max=100.0),
    ParamSpec('perception_max_age_s', 1.0, 'hold when the newest opening or gripper pose is older than this',
              min=0.05, max=60.0),
    ParamSpec('dynamics_timeout_s', 1.0, 'hold when the dynamics_node has not replied within this',
              min=0.05, max=60.0),
    ParamSpec('motion_timeout_s', 5.0, 'time the robot gets to reach a command before tracking counts',
              min=0.1, max=120.0),
    ParamSpec('tracking_tolerance', 0.02, 'hold when a gripper is further than this (m) from the last command '
              'after motion_timeout_s', min=0.001, max=0.5),
    ParamSpec('wait_for_robot_settled', True, 'lock-step with the robot: plan only from an opening and gripper '
              'poses stamped after /robot/motion_status (fake_robot_node) reports the robot settled after the '
              'last command; false (a robot without that topic): the arrival_tolerance and settle_time_s rule',
              read_only=True),
    ParamSpec('arrival_tolerance', 0.005, 'grippers within this (m) of the command have arrived; without '
              'wait_for_robot_settled the next step is planned from the first frame after that', min=1e-4, max=0.1),
    ParamSpec('settle_time_s', 0.2, 'without wait_for_robot_settled: after the grippers arrive, plan from a '
              'frame at least this much later (the cloth settles; the dynamics model predicts the settled state)',
              min=0.0, max=10.0),
    ParamSpec('body_max_offset', 0.15, 'hold when the body cloud centroid is further than this (m) from the '
              "task's body axis (a body far from the expected place)", min=0.0, max=10.0),
    ParamSpec('seed', 0, 'seed of the controller sampling', min=0, max=2 ** 31 - 1),
    ParamSpec('error_log_period_s', 2.0, 'the same kind of error is logged at most once per this period',
              min=0.1, max=600.0),
)
# Parameters that the running planner picks up when set; the others shape the planner at start-up.
LIVE_PARAMETERS = ('control_rate_hz', 'perception_max_age_s', 'dynamics_timeout_s', 'motion_timeout_s',
                   'tracking_tolerance', 'arrival_tolerance', 'settle_time_s', 'body_max_offset', 'error_log_period_s')


def axis_offset(points, task):
    """Distance of the cloud's centroid from the task's body axis line."""
    relative = points.mean(axis=0) - task.axis_origin
    along = relative @ task.axis_direction
    return float(np.linalg.norm(relative - along * task.axis_direction))


class Inputs:
    """The newest of every input, with the node-clock time it arrived (guarded by one lock)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.opening = self.opening_stamp_ns = self.opening_received_s = None
        self.body = None
        self.grippers = self.gripper_orientations = self.grippers_received_s = self.grippers_stamp_ns = None
        self.robot_motion = None   # the robot's latest /robot/motion_status (dict)
        self.robot_command = None  # the robot's latest /robot/command_status report (dict)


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
        self.controller = make_controller(self.params['controller'], self.task, self.config, self.predictor)
        self.controller.reset(self.params['seed'])

        self.inputs = Inputs()
        self.gate = StepGate(self.params['arrival_tolerance'], self.params['settle_time_s'])
        self.settled_gate = SettledGate() if self.params['wait_for_robot_settled'] else None
        self._publish_lock = threading.Lock()   # e-stop, restart and publication exclude each other
        self._controller_lock = threading.Lock()  # act() and reset() never overlap
        self.episode_id = 0        # bumped by every e-stop and restart; a target carries the id it was planned in
        self.restart_pending = False
        self.halt_confirmed = True
        self.estopped = False
        self.estop_asserted = False
        self.estop_reason = None
        self.episode = {'step': 0, 'done': False, 'result': None}
        self.status = {}
        self._status_lock = threading.Lock()
        self.counts = {'published': 0, 'guard_rejections': 0, 'holds': 0, 'robot_refusals': 0, 'halts_sent': 0}
        self.consecutive_controller_holds = 0
        self.consecutive_refusals = 0   # targets of ours the robot refused in a row (lock-step only)
        self.fresh_after_s = None   # /mpc/restart: plan only from an opening received after it (node clock)
        self.max_consecutive_holds = int(self.config['evaluation']['max_consecutive_holds'])
        self._guard_cache = (None, None)  # (body bytes, CommandGuard)
        self._success_cache = (None, None)

        source = self.params['observation_source']
        prefix = '/perception' if source == 'perception' else '/sim'
        # depth 1: only the newest opening matters; one queued behind it would only be planned from late
        self.create_subscription(PointCloud2, f'{prefix}/opening_points', self._on_opening, sensor_data_qos(depth=1))
        self.create_subscription(PointCloud2, f'{prefix}/body_points', self._on_body,
                                 latched_qos() if source == 'perception' else sensor_data_qos())
        self.create_subscription(PoseArray, '/ee_poses', self._on_ee_poses, sensor_data_qos())
        # the motion status also confirms that a halt arrived, so it is read with or without the lock-step
        self.create_subscription(String, '/robot/motion_status', self._on_robot_motion, latched_qos(depth=10))
        if self.settled_gate is not None:
            self.create_subscription(String, '/robot/command_status', self._on_robot_command, 10)
        self.create_subscription(Bool, '/emergency_stop', self._on_estop_topic, command_qos())
        self.create_service(Trigger, '/mpc/emergency_stop', self._on_estop_service)
        self.create_service(Trigger, '/mpc/restart', self._on_restart)
        self.target_pub = self.create_publisher(PoseArray, '/bimanual_target', command_qos())
        self.halt_pub = self.create_publisher(String, '/robot/halt', command_qos())
        self.heartbeat_pub = self.create_publisher(Header, '/robot/heartbeat', command_qos())
        self.marker_pub = self.create_publisher(MarkerArray, '/mpc/markers', 10)
        self.status_pub = self.create_publisher(String, '/mpc/status', 10)

        self._wake = threading.Event()
        self._running = True
        self._planner = threading.Thread(target=self._planner_loop, name='mpc-planner', daemon=True)
        self._planner.start()

    def _in_process_predictor(self):
        import torch

        from garment_insertion_ros.dynamics.predictor import Predictor
        from garment_insertion_ros.nodes.dynamics_node import checkpoint_path
        torch.set_num_threads(1)  # see dynamics_node's torch_threads: more threads are slower here
        return Predictor.from_checkpoint(str(checkpoint_path(self.params['checkpoint'])), scale=self.task.scale)

    def _parameters_set(self, parameters):
        for parameter in parameters:
            self.params[parameter.name] = parameter.value
            if parameter.name not in LIVE_PARAMETERS:
                self.get_logger().warning(f"'{parameter.name}' takes effect after a node restart")
        self.report_error.period_s = self.report_hold.period_s = self.params['error_log_period_s']
        self.gate.arrival_tolerance_m = self.params['arrival_tolerance']
        self.gate.settle_time_s = self.params['settle_time_s']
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

    def _on_opening(self, msg):
        try:
            opening = self._cloud(msg, 'opening')
        except ValueError as exc:
            self.report_error('opening', f'opening rejected: {exc}')
            return
        with self.inputs.lock:
            self.inputs.opening = opening
            self.inputs.opening_stamp_ns = time_msg_to_ns(msg.header.stamp)
            self.inputs.opening_received_s = self._now_s()
        self._wake.set()

    def _on_body(self, msg):
        try:
            body = self._cloud(msg, 'body')
        except ValueError as exc:
            self.report_error('body', f'body rejected: {exc}')
            return
        with self.inputs.lock:
            self.inputs.body = body

    def _on_ee_poses(self, msg):
        try:
            positions = pose_array_positions(msg)
        except ValueError as exc:
            self.report_error('ee_poses', f'/ee_poses rejected: {exc}')
            return
        with self.inputs.lock:
            self.inputs.grippers = positions
            self.inputs.gripper_orientations = [p.orientation for p in msg.poses]
            self.inputs.grippers_received_s = self._now_s()
            self.inputs.grippers_stamp_ns = time_msg_to_ns(msg.header.stamp)

    def _on_robot_motion(self, msg):
        self._store_robot_json(msg, '/robot/motion_status', 'robot_motion')

    def _on_robot_command(self, msg):
        self._store_robot_json(msg, '/robot/command_status', 'robot_command')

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
        with self.inputs.lock:
            setattr(self.inputs, field, value)
        self._wake.set()

    # --- e-stop and restart -----------------------------------------------------------------------------

    def _emergency_stop(self, why):
        with self._publish_lock:  # no target can be published after this returns
            first = not self.estopped
            self.estopped, self.estop_reason = True, why
            self.episode_id += 1   # a decision in flight belongs to the stopped episode: it is never published
            self.halt_confirmed = False
            self.gate.clear()
            if self.settled_gate is not None:
                self.settled_gate.clear()
        self._send_halt(why)   # at once; the planner thread repeats it until the robot reports halted
        if first:
            self.get_logger().error(f'EMERGENCY STOP: {why}; robot halted, /mpc/restart resumes')
        self._publish_status('estopped', why)

    def _send_halt(self, why):
        """Ask the robot to stop where it is. Never guard-checked: a stop must reach the robot from any state
        (a gripper inside the clearance distance or outside the workspace included)."""
        self.halt_pub.publish(String(data=why))
        self.counts['halts_sent'] += 1

    def _confirm_halt(self, motion):
        """While e-stopped: repeat the halt every cycle until /robot/motion_status says halted (at rest)."""
        if self.halt_confirmed:
            return
        if motion is not None and motion.get('halted') and motion.get('phase') != 'moving':
            self.halt_confirmed = True
            return
        self._send_halt(self.estop_reason)

    def _on_estop_topic(self, msg):
        self.estop_asserted = bool(msg.data)
        if msg.data:
            self._emergency_stop('e-stop asserted on /emergency_stop')

    def _on_estop_service(self, request, response):
        self._emergency_stop('e-stop requested on /mpc/emergency_stop')
        response.success, response.message = True, 'stopped; call /mpc/restart to resume'
        return response

    def _on_restart(self, request, response):
        if self.estop_asserted:
            response.success = False
            response.message = 'refused: /emergency_stop is still True; publish False first'
            return response
        with self._publish_lock:
            self.estopped, self.estop_reason = False, None
            self.episode_id += 1           # a decision planned before this is never published
            self.restart_pending = True    # the planner thread resets the controller (it alone calls act())
            self.fresh_after_s = self._now_s()  # the current state: a frame from before the restart is stale
        self.get_logger().info('restarted: new episode from the current state')
        response.success, response.message = True, 'restarted'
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
        with self.inputs.lock:
            i = self.inputs
            return (i.opening, i.opening_stamp_ns, i.opening_received_s, i.body, i.grippers,
                    i.gripper_orientations, i.grippers_received_s, i.grippers_stamp_ns, i.robot_motion,
                    i.robot_command)

    def _hold_reasons(self, now, opening, opening_received, body, grippers, grippers_received, motion=None):
        p = self.params
        reasons = [staleness_reason('opening', opening_received, now, p['perception_max_age_s']),
                   staleness_reason('gripper pose', grippers_received, now, p['perception_max_age_s']),
                   None if body is not None else 'no body cloud received yet']
        if self.target_pub.get_subscription_count() == 0:  # a target now would be lost (volatile QoS)
            reasons.append('no robot subscribed to /bimanual_target yet')
        if self.settled_gate is not None and motion is None:
            reasons.append('no /robot/motion_status received yet (a robot that does not publish it needs '
                           'wait_for_robot_settled:=false)')
        if body is not None:
            offset = axis_offset(body, self.task)
            if offset > p['body_max_offset']:
                reasons.append(f'body cloud centroid is {offset:.3f} m from the expected body axis '
                               f'(body_max_offset {p["body_max_offset"]:.3f} m)')
        reasons.append(tracking_reason(grippers, self.gate.command, p['tracking_tolerance'],
                                       self.gate.seconds_since_command(now), p['motion_timeout_s']))
        return [r for r in reasons if r]

    def _start_new_episode(self):
        """After /mpc/restart, in the planner thread: no act() can be running while the controller resets."""
        with self._publish_lock:
            if not self.restart_pending:
                return
            self.restart_pending = False
            self.gate.clear()
            if self.settled_gate is not None:
                self.settled_gate.clear()
            self.episode = {'step': 0, 'done': False, 'result': None}
            self.consecutive_controller_holds = 0
            self.consecutive_refusals = 0
        with self._controller_lock:
            self.controller.reset(self.params['seed'])

    def _cycle(self):
        if self.estopped:
            with self.inputs.lock:
                motion = self.inputs.robot_motion
            self._confirm_halt(motion)
            return self._publish_status('estopped', self.estop_reason)
        self._start_new_episode()
        episode_id = self.episode_id   # a target planned in this cycle is published only in this episode
        if self.episode['done']:
            return self._publish_status('done', None)
        now = self._now_s()
        (opening, stamp_ns, received, body, grippers, orientations, grippers_received, grippers_stamp_ns,
         motion, command_report) = self._snapshot()
        reasons = self._hold_reasons(now, opening, received, body, grippers, grippers_received, motion)
        if reasons:
            return self._hold('; '.join(reasons))
        refusal = self._refusal_of_last_target(command_report)
        if refusal:
            return self._robot_refused(refusal)
        stamp = stamp_ns * 1e-9
        if self.settled_gate is not None:
            waiting = self.settled_gate.waiting_for(motion, stamp_ns, grippers_stamp_ns)
        else:
            waiting = None if self.gate.ready(grippers, stamp, now) else 'the grippers to arrive and settle'
        if not waiting and self.fresh_after_s is not None and received < self.fresh_after_s:
            waiting = 'an opening received after the restart'
        with self._status_lock:
            self.status['waiting_for'] = waiting
        if waiting:
            return self._publish_status('moving', None)
        assessment = self._success_rule(body).assess(opening)
        with self._status_lock:
            self.status.update(coverage=round(assessment.coverage, 4), depth=round(assessment.depth_quantile, 4))
        if assessment.success or self._out_of_steps():
            return self._finish(assessment)
        rng_state = _random_state(self.controller)
        try:
            observation = Observation(opening, body, grippers)
            with self._controller_lock:
                decision = self.controller.act(observation)
        except DynamicsUnavailable as exc:
            _restore_random_state(self.controller, rng_state)  # the retry samples the same candidates
            return self._hold(str(exc))
        if decision.hold:
            return self._controller_hold(f"controller holds: {decision.info.get('reason', 'no reason given')}",
                                         assessment)
        verdict = self._guard(body).check(grippers, decision.targets, body)
        if not verdict.ok:
            self.counts['guard_rejections'] += 1
            return self._controller_hold('guard refused the target: ' + '; '.join(verdict.reasons), assessment)
        if not self._publish_target(decision.targets, orientations, now, stamp_ns, episode_id):
            return self._publish_status('estopped' if self.estopped else 'holding',
                                        self.estop_reason or 'the episode restarted while this target was planned')
        self.consecutive_controller_holds = 0
        timings = {k: round(v, 2) for k, v in decision.info.get('timings', {}).items()}
        frame_to_target_ms = (self._now_s() - stamp) * 1e3
        with self._status_lock:
            self.status.update(cost=decision.info.get('cost'),
                               frame_to_target_ms=round(frame_to_target_ms, 2), controller_ms=timings,
                               dynamics_round_trip_ms=getattr(self.predictor.predictor, 'last_round_trip_ms', None),
                               stages_ms=self._latency_stages(stamp, received, now, frame_to_target_ms, timings))
        self._publish_markers(decision)
        self._publish_status('moving', None)

    def _latency_stages(self, stamp, received, cycle_start, frame_to_target_ms, timings):
        """Where the frame -> target latency went (ms): the frame's trip through perception to this node,
        the wait for the planning cycle, the controller's stages with the dynamics round trip split up
        (remote), and the rest (watchdogs, success rule, guard, publication)."""
        stages = {'frame_to_receive_ms': (received - stamp) * 1e3,
                  'receive_to_cycle_ms': (cycle_start - received) * 1e3}
        stages.update({f'controller_{k}': v for k, v in timings.items() if k != 'total_ms'})
        stages.update({f'dynamics_{k}': v for k, v in getattr(self.predictor.predictor, 'last_timings_ms', {}).items()})
        stages['other_ms'] = frame_to_target_ms - (cycle_start - stamp) * 1e3 - timings.get('total_ms', 0.0)
        return {k: round(v, 2) for k, v in stages.items()}

    def _controller_hold(self, reason, assessment):
        """A hold the controller or the guard chose (not a watchdog's): the episode ends after
        evaluation.max_consecutive_holds of them in a row, the controller is stuck."""
        self.consecutive_controller_holds += 1
        if self.consecutive_controller_holds >= self.max_consecutive_holds:
            self.get_logger().warning(f'{self.consecutive_controller_holds} holds in a row, last: {reason}')
            return self._finish(assessment)
        return self._hold(reason)

    def _refusal_of_last_target(self, report):
        """The robot's reason when it refused the target we are waiting on (lock-step only), else None;
        an accepted report of that target ends a run of refusals."""
        if self.settled_gate is None or report is None or self.settled_gate.command_stamp_ns is None:
            return None
        if report.get('stamp_ns') != self.settled_gate.command_stamp_ns:
            return None
        if report.get('accepted'):
            self.consecutive_refusals = 0
            return None
        return str(report.get('reason') or 'no reason given')

    def _robot_refused(self, reason):
        """The robot did not move: plan again from the state it is still in, up to
        evaluation.max_consecutive_holds refusals in a row; then the episode ends ('robot_refused')."""
        self.settled_gate.clear()
        self.counts['robot_refusals'] += 1
        self.consecutive_refusals += 1
        message = f'the robot refused the last target: {reason}'
        with self._status_lock:
            self.status['last_robot_refusal'] = reason
        if self.consecutive_refusals >= self.max_consecutive_holds:
            self.episode.update(done=True, result='robot_refused')
            self.get_logger().warning(f'{self.consecutive_refusals} targets refused in a row, last: {reason}; '
                                      'episode ended (/mpc/restart to try again)')
            return self._publish_status('done', message)
        return self._hold(message)

    def _out_of_steps(self):
        return self.task.step_budget > 0 and self.episode['step'] >= self.task.step_budget

    def _finish(self, assessment):
        result = 'success' if assessment.success else self._success_rule(None).failure_reason(assessment)
        self.episode.update(done=True, result=result)
        self.get_logger().info(f"episode ended after {self.episode['step']} steps: {result} (observed coverage "
                               f'{assessment.coverage:.2f})')
        self._publish_status('done', None)

    def _publish_target(self, targets, orientations, now, source_stamp_ns, episode_id):
        """Publish unless an e-stop or a restart came after the cycle that planned the target began."""
        with self._publish_lock:
            if self.estopped or episode_id != self.episode_id:
                return False
            self.target_pub.publish(self._pose_array(targets, orientations, source_stamp_ns))
            self.gate.commanded(targets, now)
            if self.settled_gate is not None:
                self.settled_gate.commanded(source_stamp_ns)  # the robot echoes the target's stamp
            self.episode['step'] += 1
            self.counts['published'] += 1
        return True

    def _pose_array(self, positions, orientations, source_stamp_ns):
        """PoseArray [left, right], stamped with the camera frame it was planned from (the robot refuses
        a target that is too old by this stamp; anyone can measure frame-to-command latency with it)."""
        msg = PoseArray()
        msg.header.frame_id = self.params['base_frame']
        msg.header.stamp = Time(nanoseconds=int(source_stamp_ns)).to_msg()
        for position, orientation in zip(positions, orientations or [None, None]):
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
            if orientation is not None:
                pose.orientation = orientation  # keep the gripper's orientation: the task is positional
            msg.poses.append(pose)
        return msg

    def _hold(self, reason):
        self.counts['holds'] += 1
        self.report_hold(reason.split(':')[0], f'holding: {reason}')
        self._publish_status('holding', reason)

    # --- cached per body ---------------------------------------------------------------------------------

    def _guard(self, body):
        key = body.tobytes() if body is not None else None
        if self._guard_cache[0] != key:
            limits = task_safety_limits(self.config['guard'], self.task, body)
            self._guard_cache = (key, CommandGuard(limits))
        return self._guard_cache[1]

    def _success_rule(self, body):
        if body is None:
            return self._success_cache[1]
        key = body.tobytes()
        if self._success_cache[0] != key:
            self._success_cache = (key, SuccessRule(self.task, body, self.config['success']))
        return self._success_cache[1]

    # --- outputs ------------------------------------------------------------------------------------------

    def _publish_markers(self, decision):
        self.marker_pub.publish(mpc_markers.planner_markers(
            self.params['base_frame'], self.get_clock().now().to_msg(), self.task,
            candidates=self.predictor.last_targets, chosen_target=decision.targets,
            chosen_prediction=decision.info.get('predicted_opening')))

    def _publish_status(self, state, reason):
        with self._status_lock:  # the planner thread and the e-stop callbacks both report
            self.status.update(state=state, hold_reason=reason, step=self.episode['step'],
                               result=self.episode['result'], controller=self.params['controller'],
                               dynamics=self.params['dynamics'], scenario=self.params['scenario'],
                               estop=self.estopped, **self.counts)
            text = json.dumps(self.status, default=float)
        self.status_pub.publish(String(data=text))


def _random_state(controller):
    """The controller's numpy Generator state (the MPC's candidate sampling), or None if it has none."""
    rng = getattr(controller, 'rng', None)
    return rng.bit_generator.state if rng is not None and hasattr(rng, 'bit_generator') else None


def _restore_random_state(controller, state):
    if state is not None:
        controller.rng.bit_generator.state = state


def main(args=None):
    # One executor thread serves every callback, the dynamics replies included, while the planner thread
    # blocks on them; a MultiThreadedExecutor only added rclpy's thread-pool hand-over to each callback.
    return run_node(NODE_NAME, MpcNode, args,
                    expected_errors=(CheckpointError, ValueError, FileNotFoundError))


if __name__ == '__main__':
    sys.exit(main())
