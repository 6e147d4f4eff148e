"""Running one rclpy node in a background executor thread, stopped cleanly by SIGINT/SIGTERM.

Used by the CLI commands and thin nodes whose main thread does blocking work (bag playback, timed
recording) while callbacks and graph queries must keep being served.
"""
import signal
import threading

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from garment_insertion_ros.ros.middleware import use_large_image_profile


def stop_on_signals(stop):
    """SIGINT and SIGTERM set ``stop`` instead of killing the process, so that it can close what it has open
    (a bag, the arms' hold); a second one while stopping interrupts that (KeyboardInterrupt). Only possible
    from the main thread (Python's rule); elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        return

    def ask_to_stop(*_):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, ask_to_stop)


class SpinningNode:
    """Context manager: an isolated rclpy context + node whose callbacks run on a daemon thread.

    rclpy's own signal handlers are disabled: the caller decides what a signal means (see
    ``stop_on_signals``).
    """

    def __init__(self, node_name, args=None, domain_id=None, **node_kwargs):
        use_large_image_profile()   # before this process's first DDS participant
        self.context = Context()
        rclpy.init(args=args, context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = Node(node_name, context=self.context, **node_kwargs)
        except BaseException:
            rclpy.shutdown(context=self.context)
            raise
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f'{node_name}-executor', daemon=True)

    def _spin(self):
        while not self._done.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def __enter__(self):
        self._thread.start()
        return self

    def stop_spinning(self):
        """Stop running callbacks (e.g. before closing what they write to). Idempotent."""
        self._done.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    def __exit__(self, *exc_info):
        self.stop_spinning()
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
        return False
