"""arm_bridge_node: the planner's tool targets -> joint trajectories for a real arm's ros2_control controllers.

Plans, refuses and stops exactly as fake_robot_node does (robot/command_planning.py and robot/stop.py, on the
same URDF's kinematics), from the arms' measured joint_states, and drives each arm's
joint_trajectory_controller through its topic interface; it reports like the fake robot, so mpc_node's
lock-step and halt confirmation work unchanged (the core is robot/arm_bridge.py). Topic names are relative.

Subscribes (reliable):
  bimanual_target         geometry_msgs/PoseArray [left, right] tool poses, frame base: one atomic command
  left_arm/target_pose, right_arm/target_pose  geometry_msgs/PoseStamped, frame base: one arm only
  A target that is unreachable, too far, NaN/inf, in another frame, of the wrong length, stamped more than
  max_target_age_s before it would start (or not stamped), or that comes while joint_states are missing or
  older than joint_state_timeout_s, is refused as a whole: the reason goes to robot/command_status.
  joint_states            sensor_msgs/JointState of the 14 arm joints (one message or one per arm)
  emergency_stop          std_msgs/Bool: True stops the arms and refuses every target while True
  robot/halt              std_msgs/String (the reason): stop the current motion where the arms are now
  robot/heartbeat         std_msgs/Header from the commander: with the targets, it feeds the dead-man
  emergency_stop and robot/halt hear best-effort publishers too (nodes/stop_inputs.py).
  A stop (e-stop, halt, dead-man) is never checked: each controller gets a stop (stop_message) at once,
  repeated every stop_time_s until the measured joints are at rest. Ctrl-C (SIGINT) or SIGTERM of the bridge
  stops the arms it has driven the same way before it exits.
Publishes:
  <left_arm_controller>/joint_trajectory, <right_arm_controller>/joint_trajectory
                          trajectory_msgs/JointTrajectory: that arm's 7 joints, points with positions,
                          velocities and time_from_start, header.stamp 0 (start on receipt)
  robot/command_status    std_msgs/String JSON per target: accepted, reason, source, stamp_ns, ik_ms, duration_s
  robot/motion_status     std_msgs/String JSON (latched) on every change: phase (moving, settling, idle),
                          settled, stamp_ns, commands_accepted, last_command_stamp_ns, seed (None), halted,
                          halt_reason, halts, estop, joint_states ('ok' or why they cannot be used),
                          goal_reached (the measured joints at the trajectory's end; None without one)
  ee_poses                geometry_msgs/PoseArray [left, right] by FK of the measured joints, frame base,
                          stamped like the joint_states they come from
  left_arm/ee_pose, right_arm/ee_pose  geometry_msgs/PoseStamped, the same
  ~/status                std_msgs/String JSON at status_rate_hz: counters, last refusal, joint_state_age_s
"""
import json
import sys
import threading

from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header, String
from trajectory_msgs.msg import JointTrajectory

from garment_insertion_ros.control.watchdog import RateLimitedLogger
from garment_insertion_ros.nodes.node_main import run_node
from garment_insertion_ros.nodes.stop_inputs import subscribe_stop_input
from garment_insertion_ros.robot.arm_bridge import STOP_MESSAGES, ArmBridge, ArmBridgeConfig
from garment_insertion_ros.robot.command_planning import command_report, message_refusal
from garment_insertion_ros.ros.header import make_header, time_msg_to_ns
from garment_insertion_ros.ros.joint_trajectory import arm_command_to_msg
from garment_insertion_ros.ros.motion_parameters import (MOTION_PARAMETERS, STOP_PARAMETERS, motion_config,
                                                         stop_config)
from garment_insertion_ros.ros.params import ParamSpec, declare_parameters
from garment_insertion_ros.ros.poses import pose_msg, pose_orientation, pose_position
from garment_insertion_ros.ros.qos import command_qos, latched_qos

NODE_NAME = 'arm_bridge_node'
SHUTDOWN_REASON = 'arm bridge shutting down'
STOP_DELIVERY_TIMEOUT_S = 1.0   # how long the stop on shutdown waits for the controllers to acknowledge it
ARMS = ('left', 'right')
PARAMETERS = (
    ParamSpec('base_frame', 'base', 'frame_id of the robot base (targets and tool poses)', read_only=True),
    ParamSpec('left_arm_controller', 'left_arm_controller', "the left arm's joint_trajectory_controller: "
              'its trajectories go to <name>/joint_trajectory', read_only=True),
    ParamSpec('right_arm_controller', 'right_arm_controller', "the right arm's joint_trajectory_controller",
              read_only=True),
    ParamSpec('control_rate_hz', 50.0, 'rate of the dead-man, the stop repetition check and the motion status',
              min=1.0, max=500.0, read_only=True),
    ParamSpec('status_rate_hz', 2.0, '~/status rate', min=0.1, max=50.0, read_only=True),
    ParamSpec('joint_state_timeout_s', 0.5, 'targets are refused while a joint was not measured for this long '
              '(s), and the arms count as moving', min=0.01, max=10.0, read_only=True),
    ParamSpec('at_rest_velocity', 0.01, 'the arms are at rest when no measured joint moves faster (rad/s)',
              min=1e-5, max=1.0, read_only=True),
    ParamSpec('settle_time_s', 0.3, 'after the arms came to rest, the garment settles this long (s) before '
              'robot/motion_status says settled', min=0.0, max=10.0, read_only=True),
    ParamSpec('goal_tolerance', 0.01, 'the arms count as moving while a measured joint is farther than this '
              "(rad) from the end of the bridge's trajectory ...", min=1e-5, max=1.0, read_only=True),
    ParamSpec('goal_time_s', 1.0, '... for at most this long (s) after its end (then settled, goal_reached '
              'false)', min=0.0, max=60.0, read_only=True),
    ParamSpec('stop_message', 'hold_point', 'how a controller is stopped: hold_point (one point at the joints '
              'measured when the stop came, or with joint_states late where the running trajectory has them, '
              'reached in stop_time_s, zero velocity; ros2_controllers refuse an empty trajectory since Humble) '
              'or empty (no points: ROS 1 and industrial drivers)',
              choices=STOP_MESSAGES, read_only=True),
    ParamSpec('stop_time_s', 0.1, 'time_from_start of the hold point (s); the stop is sent again this often '
              'until the measured joints are at rest', min=0.005, max=2.0, read_only=True),
    *MOTION_PARAMETERS,
    *STOP_PARAMETERS,
    ParamSpec('log_period_s', 2.0, 'the same kind of refusal is logged at most once per this period',
              min=0.1, max=600.0),
)


class ArmBridgeNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        self.params = declare_parameters(self, PARAMETERS)
        self._base = self.params['base_frame']
        self._warn = RateLimitedLogger(self.get_logger().warning, self.params['log_period_s'])
        self._log_lock = threading.Lock()
        self._status_lock = threading.Lock()
        config = ArmBridgeConfig(motion=motion_config(self.params), stop=stop_config(self.params),
                                 joint_state_timeout_s=self.params['joint_state_timeout_s'],
                                 at_rest_velocity_rad_s=self.params['at_rest_velocity'],
                                 settle_time_s=self.params['settle_time_s'],
                                 goal_tolerance_rad=self.params['goal_tolerance'],
                                 goal_time_s=self.params['goal_time_s'],
                                 stop_message=self.params['stop_message'], stop_time_s=self.params['stop_time_s'])
        self.trajectory_pubs = {
            arm: self.create_publisher(JointTrajectory, f"{self.params[f'{arm}_arm_controller']}/joint_trajectory",
                                       command_qos())
            for arm in ARMS}
        self.command_status_pub = self.create_publisher(String, 'robot/command_status', 10)
        self.motion_status_pub = self.create_publisher(String, 'robot/motion_status', latched_qos())
        self.ee_array_pub = self.create_publisher(PoseArray, 'ee_poses', 10)
        self.ee_pubs = [self.create_publisher(PoseStamped, f'{arm}_arm/ee_pose', 10) for arm in ARMS]
        self.status_pub = self.create_publisher(String, '~/status', 10)
        self.bridge = ArmBridge(self._send, config, clock_ns=lambda: self.get_clock().now().nanoseconds)

        # Stops and the tick share a group of their own: neither IK planning nor joint states delay them.
        stops = MutuallyExclusiveCallbackGroup()
        estop = subscribe_stop_input(self, Bool, 'emergency_stop', self._on_estop, callback_group=stops)
        halt = subscribe_stop_input(self, String, 'robot/halt', self._on_halt, callback_group=stops)
        self._estop_topic, self._halt_topic = estop.topic_name, halt.topic_name
        self.create_subscription(Header, 'robot/heartbeat', lambda _: self.bridge.heartbeat(), command_qos(),
                                 callback_group=stops)
        self.create_timer(1.0 / self.params['control_rate_hz'], self._tick, callback_group=stops)
        self.create_timer(1.0 / self.params['status_rate_hz'], self._publish_status, callback_group=stops)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, 10,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        targets = MutuallyExclusiveCallbackGroup()   # one plan at a time (the planning kinematics)
        subscription = self.create_subscription(PoseArray, 'bimanual_target', self._on_bimanual_target,
                                                command_qos(), callback_group=targets)
        self._target_topics = {'bimanual': subscription.topic_name}
        for index, arm in enumerate(ARMS):
            subscription = self.create_subscription(
                PoseStamped, f'{arm}_arm/target_pose', lambda msg, index=index: self._on_arm_target(index, msg),
                command_qos(), callback_group=targets)
            self._target_topics[arm] = subscription.topic_name
        topics = [publisher.topic_name for publisher in self.trajectory_pubs.values()]
        self.get_logger().info(f"arm bridge up: trajectories on {topics}, stop by {self.params['stop_message']}")

    # ---- out -----------------------------------------------------------------------------------------
    def _send(self, commands):
        """Called by the bridge under its lock: trajectories or stops for both controllers."""
        if not self.context.ok():
            return
        for arm, command in commands.items():
            self.trajectory_pubs[arm].publish(arm_command_to_msg(command))

    def _report(self, outcome, source, stamp_ns):
        with self._status_lock:
            self.command_status_pub.publish(String(data=json.dumps(command_report(outcome, source, stamp_ns))))
        if not outcome.accepted:
            with self._log_lock:
                self._warn(f'refused:{source}:{outcome.reason.split(":")[0]}',
                           f'target refused ({source}): {outcome.reason}')

    def _tick(self):
        status = self.bridge.tick()
        if status is not None:
            self.motion_status_pub.publish(String(data=json.dumps(status)))

    def _publish_status(self):
        self.status_pub.publish(String(data=json.dumps(self.bridge.status())))

    # ---- in ------------------------------------------------------------------------------------------
    def _on_estop(self, msg):
        self.bridge.set_estop(bool(msg.data), f'e-stop asserted on {self._estop_topic}')
        if msg.data:
            self.get_logger().error(f'EMERGENCY STOP asserted on {self._estop_topic}: arms stopped, targets refused')
        else:
            self.get_logger().warning('e-stop released: new targets are accepted again (nothing resumes)')

    def _on_halt(self, msg):
        self.bridge.halt(f'halt requested on {self._halt_topic}: {msg.data}' if msg.data else
                         f'halt requested on {self._halt_topic}')

    def _on_joint_state(self, msg):
        problem = self.bridge.joint_state(msg.name, msg.position, msg.velocity, time_msg_to_ns(msg.header.stamp))
        if problem is not None:
            with self._log_lock:
                self._warn('joint_states', f'joint_states ignored: {problem}')
            return
        measured = self.bridge.tool_poses()
        if measured is None:
            return
        poses, stamp_ns = measured
        header = make_header(self._base, stamp_ns)
        poses = [pose_msg(position, quaternion) for position, quaternion in poses]
        for publisher, pose in zip(self.ee_pubs, poses):
            publisher.publish(PoseStamped(header=header, pose=pose))
        self.ee_array_pub.publish(PoseArray(header=header, poses=poses))

    def _on_bimanual_target(self, msg):
        topic = self._target_topics['bimanual']
        stamp_ns = time_msg_to_ns(msg.header.stamp)
        problem = message_refusal(msg.header.frame_id, self._base, topic, len(msg.poses))
        if problem is not None:
            self._report(self.bridge.refuse(problem), 'bimanual_target', None)
            return
        outcome = self.bridge.command([pose_position(p) for p in msg.poses], [pose_orientation(p) for p in msg.poses],
                                      stamp_ns)
        self._report(outcome, 'bimanual_target', stamp_ns)

    def _on_arm_target(self, index, msg):
        arm = ARMS[index]
        stamp_ns = time_msg_to_ns(msg.header.stamp)
        problem = message_refusal(msg.header.frame_id, self._base, self._target_topics[arm])
        if problem is not None:
            self._report(self.bridge.refuse(problem), f'{arm}_arm/target_pose', None)
            return
        positions, orientations = [None, None], [None, None]
        positions[index], orientations[index] = pose_position(msg.pose), pose_orientation(msg.pose)
        self._report(self.bridge.command(positions, orientations, stamp_ns), f'{arm}_arm/target_pose', stamp_ns)

    def stop(self):
        """Ctrl-C: arms this bridge has driven stop where they are, so that no motion runs on unsupervised, and
        the stop has reached the controllers' subscribers before the node goes."""
        if not self.bridge.commands_accepted:
            return
        self.bridge.halt(SHUTDOWN_REASON)
        self.get_logger().info(f'{SHUTDOWN_REASON}: both arms stopped')
        for publisher in self.trajectory_pubs.values():
            publisher.wait_for_all_acked(Duration(seconds=STOP_DELIVERY_TIMEOUT_S))

    def destroy_node(self):
        self.bridge.close()
        super().destroy_node()


def main(args=None):
    return run_node(NODE_NAME, ArmBridgeNode, args, make_executor=lambda: MultiThreadedExecutor(num_threads=4),
                    expected_errors=(ValueError,))


if __name__ == '__main__':
    sys.exit(main())
