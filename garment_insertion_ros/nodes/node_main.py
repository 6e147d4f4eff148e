"""The ``main()`` of the package's nodes: init with config/<node>.yaml, build, spin, shut down.

A bad parameter value ends the process with exit code 2 and the reason on stderr. SIGINT (Ctrl-C) and
SIGTERM only ask the node to stop: the main thread then stops spinning, lets the node send its last
messages (``node.stop()``: the arm bridge's hold), waits for the callbacks still running, destroys the node
and shuts rclpy down, in that order and in this one thread. rclpy's own signal handlers are off: they shut
the context down from a thread of their own, before a last message can go out and while this thread may
still be tearing the node down (the likely cause of the segmentation faults seen on Ctrl-C). A second signal
while stopping interrupts the stop (KeyboardInterrupt).
"""
import sys
import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from garment_insertion_ros.ros.middleware import use_large_image_profile
from garment_insertion_ros.ros.params import ParameterError, with_default_params
from garment_insertion_ros.ros.runtime import stop_on_signals

SPIN_PERIOD_S = 0.1        # how soon a stop asked by a signal is seen while no callback is due
CALLBACK_GRACE_S = 5.0     # how long the stop waits for callbacks still running (an IK, a planning step)


def wait_for_callbacks(executor, timeout_s):
    """Wait until no callback of ``executor`` runs. ``Executor.shutdown(timeout_sec)`` says it does this, but
    rclpy 7 (Jazzy) returns at once (it tests the shutdown flag it has just set), so wait on its work
    tracker; True when none runs any more."""
    tracker = getattr(executor, '_work_tracker', None)
    return True if tracker is None else tracker.wait(timeout_s)


def run_node(node_name, build, args=None, make_executor=SingleThreadedExecutor, expected_errors=()):
    """Run the node ``build()`` returns until a signal asks it to stop; returns the process exit code."""
    stop = threading.Event()
    stop_on_signals(stop)
    profile = use_large_image_profile()
    rclpy.init(args=with_default_params(args, node_name), signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = build()
    except (ParameterError, *expected_errors) as exc:
        print(f'{node_name}: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except BaseException:
        rclpy.try_shutdown()
        raise
    node.get_logger().info(f'Fast DDS profile: {profile}' if profile else 'middleware profile: its own defaults')
    executor = make_executor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        stop_node = getattr(node, 'stop', None)
        if stop_node is not None:
            stop_node()
        if not wait_for_callbacks(executor, CALLBACK_GRACE_S):
            print(f'{node_name}: callbacks still running {CALLBACK_GRACE_S:.0f} s after the stop', file=sys.stderr)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
