"""trajectory_msgs/JointTrajectory <-> robot.joint_commands.ArmCommand (one arm controller's trajectory).

The bridge publishes with header.stamp 0, which joint_trajectory_controller reads as "start on receipt";
times are whole nanoseconds (builtin_interfaces/Duration).
"""
from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from garment_insertion_ros.robot.joint_commands import ArmCommand

_NS_PER_S = 1_000_000_000


def seconds_to_duration(seconds):
    nanoseconds = int(round(float(seconds) * _NS_PER_S))
    return Duration(sec=nanoseconds // _NS_PER_S, nanosec=nanoseconds % _NS_PER_S)


def duration_to_seconds(duration):
    return duration.sec + duration.nanosec * 1e-9


def arm_command_to_msg(command):
    """An ArmCommand as a JointTrajectory (no points: the stop message)."""
    msg = JointTrajectory(joint_names=list(command.joint_names))
    for index, positions in enumerate(command.positions):
        point = JointTrajectoryPoint(positions=[float(v) for v in positions],
                                     time_from_start=seconds_to_duration(command.times_s[index]))
        if command.velocities:
            point.velocities = [float(v) for v in command.velocities[index]]
        msg.points.append(point)
    return msg


def msg_to_arm_command(msg):
    """A JointTrajectory as an ArmCommand; the checks (sizes, NaN, limits) are the receiver's."""
    points = list(msg.points)
    velocities = tuple(tuple(p.velocities) for p in points)
    return ArmCommand(joint_names=tuple(msg.joint_names),
                      times_s=tuple(duration_to_seconds(p.time_from_start) for p in points),
                      positions=tuple(tuple(p.positions) for p in points),
                      velocities=velocities if any(velocities) else ())
