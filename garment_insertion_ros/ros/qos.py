"""The QoS profiles the package's topics use, as fresh (mutable) rclpy profiles.

- sensor data (images, clouds): best effort, keep last few. A stale frame is worthless, a retransmit
  only adds latency; best-effort subscribers also match reliable publishers (e.g. a bag player).
- latched (body cloud, published once before the task): reliable + transient local, so a node that
  starts later still receives the last message.
- commands (gripper targets, requests): reliable, so no target is silently lost.
- best-effort commands: the second subscription of a stop input (nodes/stop_inputs.py), which a best-effort
  publisher matches too.
- /clock: reliable + volatile, like ``ros2 bag play --clock`` (rclpy's own subscription is best effort).
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def sensor_data_qos(depth=5):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def latched_qos(depth=1):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def command_qos(depth=10):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def best_effort_command_qos(depth=10):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def clock_qos(depth=10):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
