"""Subscriptions to a stop input (emergency_stop, robot/halt) that hear publishers of any QoS.

A reliable subscription does not match a best-effort publisher (an e-stop driver publishing like a sensor),
and that stop would never arrive; a best-effort one alone would let a reliable publisher's samples be lost
unrepaired. So each stop input is subscribed both ways, and ``robot.stop.FirstCopies`` passes every sample
once. Both are volatile: they match volatile and transient-local (latched) publishers alike.
"""
from garment_insertion_ros.robot.stop import FirstCopies
from garment_insertion_ros.ros.qos import best_effort_command_qos, command_qos


def subscribe_stop_input(node, msg_type, topic, callback, callback_group=None):
    """``callback(msg)`` once per sample on ``topic`` from any publisher; returns the reliable subscription
    (its ``topic_name`` is the resolved name)."""
    copies = FirstCopies()

    def deliver(msg, info):
        if copies.first(info.get('source_timestamp'), info.get('publication_sequence_number')):
            callback(msg)
    reliable = node.create_subscription(msg_type, topic, deliver, command_qos(), callback_group=callback_group)
    node.create_subscription(msg_type, topic, deliver, best_effort_command_qos(), callback_group=callback_group)
    return reliable
