"""fake_robot_node: a simulated Baxter-like robot, its RGB-D camera and the cloth scene, in place of hardware.

The cloth scene (sim.env.InsertionEnv of the ``scene`` parameter) runs in normalised units; this node
speaks metres at the scene's real scale in the robot ``base`` frame (REP 103: x forward, y left, z up).
The arms (data/robot/baxter_like.urdf, 7 DOF each) live in their own kinematic PyBullet client and never
collide with the garment or the body: after every control period the simulated grippers are moved to the
arms' tool points. The simulator's origin sits at ``scene_origin_in_base`` in the base frame.

Subscribes (reliable):
  /bimanual_target          geometry_msgs/PoseArray [left, right] tool poses, frame base: one atomic command
  /left_arm/target_pose     geometry_msgs/PoseStamped, frame base: moves the left arm only
  /right_arm/target_pose    geometry_msgs/PoseStamped, frame base: moves the right arm only
  Orientations are ignored unless ``track_orientation``. A target that is unreachable (IK + FK check),
  too far, NaN/inf, in another frame or of the wrong length, stamped more than ``max_target_age_s`` before
  it would start (or not stamped) is refused as a whole: the robot keeps its current motion, the reason
  goes to /robot/command_status and a rate-limited warning.
  /emergency_stop           std_msgs/Bool: True halts the arms at once and refuses every target while it
                            stays True; False accepts new targets again (nothing resumes by itself)
  /robot/halt               std_msgs/String (the reason): stop the current motion where the arms are now;
                            never checked, repeated by the planner until /robot/motion_status says halted
  Both stop inputs hear reliable and best-effort publishers alike (nodes/stop_inputs.py).
  /robot/heartbeat          std_msgs/Header from the commander (mpc_node): with the targets, it feeds the
                            dead-man, which halts a motion after ``deadman_timeout_s`` without either
  These rules live in robot/stop.py and robot/runner.py, and hold with no planner running.
  left_arm_controller/joint_trajectory, right_arm_controller/joint_trajectory
                            trajectory_msgs/JointTrajectory, as each arm's ros2_control joint_trajectory_controller
                            takes it (arm_bridge_node sends them): replaces that arm's motion on receipt
                            (header.stamp is not used), straight between the points, slowed down to speed_scale x
                            the velocity limits where the times ask for more; refused as a whole for joints that
                            are not the arm's, wrong sizes, NaN, times not increasing or positions outside the
                            joint limits; no points: stop and hold. The stop inputs above apply to them too.
  With cartesian_targets false the three target topics are not subscribed (only trajectories move the arms).
  /perception/body_points   (latched; only with ``garment_after_body_capture``): until it arrives the camera
                            shows the body alone, then the garment too, as if the robot brought it in once the
                            body was captured
Publishes:
  /clock                    rosgraph_msgs/Clock, robot time, every control period (only with ``publish_clock``;
                            every stamp below is then robot time, and the other nodes run with
                            use_sim_time:=true: the simulation falls behind the wall clock when a period's work
                            takes longer, and the robot's rates, timeouts and the person's speed are in its time)
  /joint_states             sensor_msgs/JointState (14 joints, left_s0 .. right_w2) every control period
  /left_arm/ee_pose, /right_arm/ee_pose  geometry_msgs/PoseStamped tool poses, frame base
  /ee_poses                 geometry_msgs/PoseArray [left, right], frame base
  /camera/color/image_raw   sensor_msgs/Image rgb8         (sensor-data QoS, frame camera_color_optical_frame)
  /camera/aligned_depth_to_color/image_raw  sensor_msgs/Image 16UC1 mm or 32FC1 m (REP 118, ``depth_encoding``)
  /camera/color/camera_info sensor_msgs/CameraInfo (pinhole, no distortion)
  /camera/pose              geometry_msgs/PoseStamped base_T_camera_color_optical_frame (latched): there is no
                            tf2 on PyPI, so this pose stands in for the static transform
  /extra_camera_<i>/...     the same four topics for each of the scene's extra_cameras (cameras beside the body;
                            i = 1, 2, ...), frame extra_camera_<i>_color_optical_frame, stamped like /camera's frame;
                            a camera is rendered and published only while its images have a subscriber
  /sim/opening_points       sensor_msgs/PointCloud2 ground-truth ordered opening (x, y, z float32), frame base,
                            stamped like the camera frame it goes with
  /sim/body_points          sensor_msgs/PointCloud2 ground-truth body surface where the body is now (it moves
                            with ``body_motion``), frame base, stamped like the camera frame (latched + periodic)
  /sim/task_status          std_msgs/String JSON at status_rate_hz: seed, step (commands executed), ready,
                            moving, settling, commands_accepted, commands_refused, last_refusal, sim_steps,
                            robot_time_s, phase (moving, settling or idle), failure (sticky per episode: None,
                            or for a move past the scene's strain limit 'blowup' = a real simulator explosion,
                            'caught_on_body' or 'overstretched', as control/episode.py reports it),
                            failure_detail, failure_strain, max_strain_while_body_moved (the garment's largest
                            strain in the ticks the body moved; None while it has not), blowup (failure ==
                            'blowup'), depth_m (mean opening depth along the task axis), depth_quantile_m,
                            target_depth_m, coverage,
                            depth_reached, success, touching (control/success.py's rule), heartbeat_age_s
                            (s since the last /robot/heartbeat, None before the first), sim_steps_per_s,
                            tick_ms_median, tick_ms_max, real_time_factor, running, error (only when not ready)
  /robot/command_status     std_msgs/String JSON per command: accepted, reason, source, stamp_ns (the
                            target's header stamp), ik_ms, duration_s (joint trajectories too: source is their
                            topic, reason says when one was slowed down)
  /robot/motion_status      std_msgs/String JSON (latched), published when the motion phase changes: phase
                            (moving, settling, idle), settled (phase idle: arms and cloth at rest until the next
                            command), stamp_ns (node clock when this phase began: every /ee_poses, camera frame
                            and cloud stamped at or after it shows that state), commands_accepted,
                            last_command_stamp_ns (header stamp of the last accepted target; None since the
                            reset), seed, halted (stopped by a halt, e-stop or the dead-man, until the next
                            accepted command or reset), halt_reason, halts, estop. The planner's lock-step
                            handshake (mpc_node wait_for_robot_settled) and its proof that a stop arrived.
Services (std_srvs):
  /fake_robot_node/reset        Trigger: rebuild the scene at parameter ``seed`` (the seeded initial state)
  /fake_robot_node/set_running  SetBool: true runs the simulation and the arms, false pauses both (the camera keeps
                    publishing the paused scene, as a real camera would)
"""
import json
import sys
import threading

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Bool, Header, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from garment_insertion_ros.control.watchdog import RateLimitedLogger
from garment_insertion_ros.nodes.camera_publishers import CameraPublishers, extra_camera_names
from garment_insertion_ros.nodes.fake_robot_parameters import PARAMETERS, build_robot
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.nodes.stop_inputs import subscribe_stop_input
from garment_insertion_ros.robot.command_planning import command_report, message_refusal
from garment_insertion_ros.robot.runner import RobotRunner
from garment_insertion_ros.robot.stop import StopConfig
from garment_insertion_ros.ros.header import make_header, time_msg_to_ns, to_time_msg
from garment_insertion_ros.ros.joint_trajectory import msg_to_arm_command
from garment_insertion_ros.ros.params import declare_parameters
from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.poses import pose_msg, pose_orientation, pose_position
from garment_insertion_ros.ros.qos import clock_qos, command_qos, latched_qos, sensor_data_qos

NODE_NAME = 'fake_robot_node'
class FakeRobotNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        self.params = declare_parameters(self, PARAMETERS)
        self._base = self.params['base_frame']
        self._log_lock = threading.Lock()
        self._warn = RateLimitedLogger(self.get_logger().warning, self.params['log_period_s'])
        self._error = RateLimitedLogger(self.get_logger().error, self.params['log_period_s'])
        self._publish_lock = threading.Lock()   # command status is published from two threads

        sensor = sensor_data_qos()
        self.joint_pub = self.create_publisher(JointState, 'joint_states', 10)
        self.ee_pubs = [self.create_publisher(PoseStamped, f'{arm}_arm/ee_pose', 10) for arm in ('left', 'right')]
        self.ee_array_pub = self.create_publisher(PoseArray, 'ee_poses', 10)
        self.camera = CameraPublishers(self, 'camera', self.params['camera_frame'], self.params['depth_encoding'],
                                       self._base)
        self.opening_pub = self.create_publisher(PointCloud2, 'sim/opening_points', sensor)
        self.body_pub = self.create_publisher(PointCloud2, 'sim/body_points', latched_qos())
        self.status_pub = self.create_publisher(String, 'sim/task_status', 10)
        self.command_status_pub = self.create_publisher(String, 'robot/command_status', 10)
        self.motion_status_pub = self.create_publisher(String, 'robot/motion_status', latched_qos())
        self._motion_key = None
        # publish_clock: robot time counted from the node clock's reading at start-up (stamps stay near wall time)
        self.clock_pub = self.create_publisher(Clock, '/clock', clock_qos()) if self.params['publish_clock'] else None
        self._clock_epoch_ns = self.get_clock().now().nanoseconds

        robot = build_robot(self.params)
        self.scene_frame = robot.frame
        # The scene's cameras beside the body (scene file extra_cameras), for perception_node's extra_cameras.
        self.extra_cameras = [CameraPublishers(self, name, f'{name}_color_optical_frame', self.params['depth_encoding'],
                                               self._base) for name in extra_camera_names(robot.extra_cameras)]
        stops = StopConfig(max_target_age_s=self.params['max_target_age_s'],
                           deadman_timeout_s=self.params['deadman_timeout_s'])
        self.runner = RobotRunner(robot, listener=self, camera_period_s=1.0 / self.params['camera_rate_hz'],
                                  status_period_s=1.0 / self.params['status_rate_hz'], stop_config=stops,
                                  clock_ns=self._now_ns)
        outcome = robot.reset(self.params['seed'])  # before the thread starts: no race
        self._report_reset(outcome)
        if self.params['garment_after_body_capture']:
            # The robot brings the garment into the camera's view once perception has captured the body.
            robot.garment_in_view = False
            self.create_subscription(PointCloud2, 'perception/body_points', self._on_body_captured, latched_qos())
        self.runner.set_running(self.params['start_running'])

        # The stop inputs have a group of their own and only set flags for the simulation thread, so neither a
        # reset (which waits for that thread) nor a burst of targets can delay them.
        stops_group = MutuallyExclusiveCallbackGroup()
        subscribe_stop_input(self, Bool, 'emergency_stop', self._on_estop, callback_group=stops_group)
        subscribe_stop_input(self, String, 'robot/halt', self._on_halt, callback_group=stops_group)
        self.create_subscription(Header, 'robot/heartbeat', self._on_heartbeat, command_qos(),
                                 callback_group=stops_group)
        group = ReentrantCallbackGroup()  # a reset waits for the simulation thread; targets keep flowing
        if self.params['cartesian_targets']:
            self.create_subscription(PoseArray, 'bimanual_target', self._on_bimanual_target, command_qos(),
                                     callback_group=group)
            for index, arm in enumerate(('left', 'right')):
                self.create_subscription(PoseStamped, f'{arm}_arm/target_pose',
                                         lambda msg, index=index: self._on_arm_target(index, msg), command_qos(),
                                         callback_group=group)
        for arm in ('left', 'right'):
            topic = f'{arm}_arm_controller/joint_trajectory'
            self.create_subscription(JointTrajectory, topic, lambda msg, arm=arm, topic=topic:
                                     self.runner.submit_arm_trajectory(arm, msg_to_arm_command(msg), topic),
                                     command_qos(), callback_group=group)
        self.create_service(Trigger, '~/reset', self._on_reset, callback_group=group)
        self.create_service(SetBool, '~/set_running', self._on_set_running, callback_group=group)
        self.runner.start()
        readiness = 'ready' if robot.ready else 'up but NOT READY (reset failed, see above)'
        self.get_logger().info(f"fake robot {readiness}: scene '{self.params['scene']}' at scale "
                               f"{self.scene_frame.scale:.3f} m, origin {self.scene_frame.origin_in_base.tolist()} "
                               f'in {self._base}, seed {self.params["seed"]}')

    # ---- commands in ----------------------------------------------------------------------------------
    def _on_estop(self, msg):
        self.runner.set_estop(bool(msg.data), 'e-stop asserted on /emergency_stop')
        if msg.data:
            self.get_logger().error('EMERGENCY STOP asserted on /emergency_stop: arms halted, targets refused')
        else:
            self.get_logger().warning('e-stop released: new targets are accepted again (nothing resumes)')

    def _on_halt(self, msg):
        self.runner.request_halt(f'halt requested on /robot/halt: {msg.data}' if msg.data else
                                 'halt requested on /robot/halt')

    def _on_heartbeat(self, msg):
        self.runner.alive()

    def _on_bimanual_target(self, msg):
        problem = message_refusal(msg.header.frame_id, self._base, 'bimanual_target', len(msg.poses))
        if problem is not None:
            self.runner.refuse_input(problem, 'bimanual_target')
            return
        positions = [pose_position(pose) for pose in msg.poses]
        orientations = [pose_orientation(pose) for pose in msg.poses]
        stamp_ns = time_msg_to_ns(msg.header.stamp)
        self.runner.submit_target(positions, orientations, 'bimanual_target', tag=stamp_ns, stamp_ns=stamp_ns)

    def _on_arm_target(self, index, msg):
        arm = ('left', 'right')[index]
        problem = message_refusal(msg.header.frame_id, self._base, f'{arm}_arm/target_pose')
        if problem is not None:
            self.runner.refuse_input(problem, f'{arm}_arm/target_pose')
            return
        positions, orientations = [None, None], [None, None]
        positions[index], orientations[index] = pose_position(msg.pose), pose_orientation(msg.pose)
        stamp_ns = time_msg_to_ns(msg.header.stamp)
        self.runner.submit_target(positions, orientations, f'{arm}_arm/target_pose', tag=stamp_ns, stamp_ns=stamp_ns)

    def _on_reset(self, request, response):
        seed = int(self.get_parameter('seed').value)
        outcome = self.runner.request_reset(seed)
        self._report_reset(outcome)
        for camera in [self.camera] + self.extra_cameras:
            camera.forget_pose()
        response.success = outcome.accepted
        response.message = f'reset to seed {seed}' if outcome.accepted else outcome.reason
        return response

    def _on_set_running(self, request, response):
        self.runner.set_running(request.data)
        response.success = True
        response.message = 'running' if request.data else 'paused'
        return response

    def _report_reset(self, outcome):
        if outcome.accepted:
            self.get_logger().info(f'reset: {outcome.details}')
        else:
            self.get_logger().error(f'reset failed, the robot refuses every target until a reset succeeds: '
                                    f'{outcome.reason}')

    def _now_ns(self):
        """What the robot stamps its messages with: robot time with publish_clock, else the node's clock."""
        if self.clock_pub is None:
            return self.get_clock().now().nanoseconds
        return self._clock_epoch_ns + int(round(self.runner.robot.robot_time * 1e9))

    # ---- listener of the simulation thread ------------------------------------------------------------
    def on_state(self, state):
        if not self.context.ok():  # shutting down: the simulation thread may still be finishing a tick
            return
        stamp = to_time_msg(self._now_ns())
        if self.clock_pub is not None:   # the new time first: what follows is stamped with it
            self.clock_pub.publish(Clock(clock=stamp))
        joints = JointState(header=make_header('', stamp), name=list(state.joint_names),
                            position=[float(v) for v in state.joint_positions],
                            velocity=[float(v) for v in state.joint_velocities])
        self.joint_pub.publish(joints)
        poses = [pose_msg(position, quaternion) for position, quaternion in state.tool_poses]
        for publisher, pose in zip(self.ee_pubs, poses):
            publisher.publish(PoseStamped(header=make_header(self._base, stamp), pose=pose))
        self.ee_array_pub.publish(PoseArray(header=make_header(self._base, stamp), poses=poses))
        self._publish_motion_status(state, stamp)

    def _publish_motion_status(self, state, stamp):
        """On every change of phase or command: what the robot is doing, since ``stamp`` (the same stamp as
        the poses just published; the camera frames of this state come later in the same thread)."""
        key = (state.phase, state.commands_accepted, state.command_tag, self.runner.robot.seed, state.halted,
               state.halts, state.estop)
        if key == self._motion_key:
            return
        self._motion_key = key
        status = {'phase': state.phase, 'settled': state.phase == 'idle', 'stamp_ns': time_msg_to_ns(stamp),
                  'commands_accepted': state.commands_accepted, 'last_command_stamp_ns': state.command_tag,
                  'seed': self.runner.robot.seed, 'halted': state.halted, 'halt_reason': state.halt_reason,
                  'halts': state.halts, 'estop': state.estop}
        self.motion_status_pub.publish(String(data=json.dumps(status)))

    def _on_body_captured(self, msg):
        if not self.runner.robot.garment_in_view:
            self.runner.robot.garment_in_view = True
            self.get_logger().info('the body is captured (perception/body_points): the garment comes into view')

    def on_camera(self, frame, opening_base, body_base):
        if not self.context.ok():  # shutting down: the simulation thread may still be finishing a tick
            return
        stamp = to_time_msg(self._now_ns())
        self.camera.publish(frame, self._base_T(frame), stamp)
        # Rendered here, in the simulation thread, for the same state; only those someone subscribes to (the
        # rendering takes the simulation's CPU).
        wanted = [index for index, publishers in enumerate(self.extra_cameras) if publishers.wanted()]
        if wanted:
            for index, extra in zip(wanted, self.runner.robot.render_extra_cameras(wanted)):
                self.extra_cameras[index].publish(extra, self._base_T(extra), stamp)
        self.opening_pub.publish(xyz_to_pointcloud2(np.asarray(opening_base, np.float32), self._base, stamp))
        self.body_pub.publish(xyz_to_pointcloud2(np.asarray(body_base, np.float32), self._base, stamp))

    def _base_T(self, frame):
        return self.scene_frame.transform_to_base(frame.world_T_camera, translation_in_metres=True)

    def on_status(self, status):
        if not self.context.ok():  # shutting down: the simulation thread may still be finishing a tick
            return
        self.status_pub.publish(String(data=json.dumps(status, default=_json_default)))

    def on_command(self, outcome, source, tag):
        if not self.context.ok():  # shutting down: the simulation thread may still be finishing a tick
            return
        report = command_report(outcome, source, tag)   # tag: the target's header stamp
        with self._publish_lock:
            self.command_status_pub.publish(String(data=json.dumps(report)))
        if not outcome.accepted:
            with self._log_lock:
                self._warn(f'refused:{source}:{outcome.reason.split(":")[0]}', f'target refused ({source}): {outcome.reason}')

    def on_error(self, text):
        if not self.context.ok():  # shutting down: the simulation thread may still be finishing a tick
            return
        with self._log_lock:
            self._error(text.split('\n')[0], text)

    def destroy_node(self):
        self.runner.stop()
        self.runner.robot.close()
        super().destroy_node()


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def main(args=None):
    # One thread stays free for the stop inputs during a reset.
    return run_node(NODE_NAME, FakeRobotNode, args, make_executor=lambda: MultiThreadedExecutor(num_threads=3),
                    expected_errors=(FileNotFoundError, ValueError))


if __name__ == '__main__':
    sys.exit(main())
