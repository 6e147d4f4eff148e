"""The ``main()`` of the package's planner-side nodes: init with config/<node>.yaml, build, spin, shut down.

A bad parameter value ends the process with exit code 2 and the reason on stderr. Ctrl-C (SIGINT) and
SIGTERM shut rclpy down; a callback still running at that moment may fail to publish on the dead
context, which is part of a normal shutdown, not an error.
"""
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from garment_insertion_ros.ros.params import ParameterError, with_default_params


def shutting_down(wait_s=1.0):
    """True when rclpy is shutting down: a callback that fails while the signal handler tears the context
    down (in its own thread) is part of a normal shutdown, so wait a moment for the shutdown to show."""
    deadline = time.monotonic() + wait_s
    while rclpy.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def run_node(node_name, build, args=None, make_executor=SingleThreadedExecutor, expected_errors=()):
    """Run the node ``build()`` returns until shutdown; returns the process exit code."""
    rclpy.init(args=with_default_params(args, node_name))
    try:
        node = build()
    except (ParameterError, *expected_errors) as exc:
        print(f'{node_name}: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):   # Ctrl-C while it was still setting up
        rclpy.try_shutdown()
        return 0
    except Exception:
        if not shutting_down():
            raise
        rclpy.try_shutdown()   # Ctrl-C while it was setting up: the context went away under it (RCLError)
        return 0
    executor = make_executor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not shutting_down():
            raise  # a real failure while running
    finally:
        stop = getattr(node, 'stop', None)
        if stop is not None:
            stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
