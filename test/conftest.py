"""Fixtures shared by every test module: isolated ROS domains, in-process rclpy, child processes."""
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # makes `helpers` importable from tests

from helpers.domains import claim_domain  # noqa: E402
from helpers.processes import ProcessFactory  # noqa: E402

from hypothesis import settings  # noqa: E402

# Property tests draw the same examples on every run, so a CI result can be reproduced; set
# HYPOTHESIS_PROFILE=explore to draw new ones (and keep any failure found as an explicit @example).
settings.register_profile('reproducible', derandomize=True)
settings.register_profile('explore', derandomize=False)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'reproducible'))


@pytest.fixture
def ros_domain_id(monkeypatch):
    """A ROS_DOMAIN_ID held by this test alone, exported (with localhost-only discovery) so that
    in-process rclpy and every child process use it."""
    lease = claim_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield lease.domain_id
    lease.release()


@pytest.fixture
def ros_context(ros_domain_id):
    """An initialised rclpy Context on the test's own domain (shut down afterwards)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id, signal_handler_options=SignalHandlerOptions.NO)
    yield context
    if context.ok():
        rclpy.shutdown(context=context)


@pytest.fixture
def ros_node(ros_context):
    """Factory for in-process nodes on ``ros_context``, spun by one background executor thread."""
    import threading

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    executor = SingleThreadedExecutor(context=ros_context)
    nodes, done = [], threading.Event()

    def spin():
        while not done.is_set() and ros_context.ok():
            executor.spin_once(timeout_sec=0.05)
    thread = threading.Thread(target=spin, daemon=True)

    def make(name, **kwargs):
        node = Node(name, context=ros_context, **kwargs)
        nodes.append(node)
        executor.add_node(node)
        if not thread.is_alive():
            thread.start()
        return node
    yield make
    done.set()
    if thread.is_alive():
        thread.join(timeout=5.0)
    executor.shutdown(timeout_sec=1.0)
    for node in nodes:
        node.destroy_node()


@pytest.fixture
def processes(ros_domain_id):
    """ProcessFactory whose children inherit this test's ROS domain; leftovers are killed."""
    factory = ProcessFactory(env=dict(os.environ, PYTHONUNBUFFERED='1'))
    yield factory
    factory.cleanup()
