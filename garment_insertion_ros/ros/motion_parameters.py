"""The motion-planning and stop-rule parameters that fake_robot_node and arm_bridge_node both declare.

Declared once here, so both robots plan and refuse with the same limits under the same names
(robot/command_planning.py and robot/stop.py are the rules themselves).
"""
from garment_insertion_ros.robot.command_planning import MotionConfig
from garment_insertion_ros.robot.stop import StopConfig
from garment_insertion_ros.ros.params import ParamSpec

MOTION_PARAMETERS = (
    ParamSpec('speed_scale', 0.3, 'fraction of the joint velocity limits the trajectories may use',
              min=0.01, max=1.0, read_only=True),
    ParamSpec('max_tool_speed', 0.1, 'tool point speed limit (m/s): quasi-static dressing', min=0.001, max=1.0,
              read_only=True),
    ParamSpec('max_travel', 0.5, 'targets farther than this (m) from the current tool point are refused',
              min=0.001, max=2.0, read_only=True),
    ParamSpec('cartesian_step', 0.01, 'spacing (m) of the IK waypoints along the straight tool paths',
              min=0.001, max=0.1, read_only=True),
    ParamSpec('max_joint_step', 0.35, 'largest joint change (rad) allowed between neighbouring waypoints',
              min=0.01, max=3.0, read_only=True),
    ParamSpec('ik_position_tolerance', 0.002, 'FK check: an IK solution missing the target by more (m) is '
              'unreachable', min=0.0001, max=0.05, read_only=True),
    ParamSpec('ik_orientation_tolerance', 0.05, 'FK check for orientations (rad), with track_orientation',
              min=0.001, max=1.0, read_only=True),
    ParamSpec('track_orientation', False, 'follow the targets\' orientations too (else position-only IK; '
              'the cloth grippers are points)', read_only=True),
)

STOP_PARAMETERS = (
    ParamSpec('max_target_age_s', 1.0, 'a target stamped longer than this (s) before it would start is refused '
              '(it was planned from a world that has moved on); must exceed the planner\'s frame-to-target '
              'latency', min=0.01, max=3600.0, read_only=True),
    ParamSpec('deadman_timeout_s', 1.0, 'a motion is halted when neither a target nor a heartbeat '
              '(/robot/heartbeat) arrived for this long (s)', min=0.05, max=60.0, read_only=True),
)


def motion_config(params):
    """The MotionConfig of a node's declared MOTION_PARAMETERS values."""
    return MotionConfig(
        speed_scale=params['speed_scale'], max_tool_speed_mps=params['max_tool_speed'],
        cartesian_step_m=params['cartesian_step'], max_joint_step_rad=params['max_joint_step'],
        max_travel_m=params['max_travel'], ik_position_tolerance_m=params['ik_position_tolerance'],
        ik_orientation_tolerance_rad=params['ik_orientation_tolerance'],
        track_orientation=params['track_orientation'])


def stop_config(params):
    return StopConfig(max_target_age_s=params['max_target_age_s'], deadman_timeout_s=params['deadman_timeout_s'])
