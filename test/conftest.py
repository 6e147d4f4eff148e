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

import torch  # noqa: E402  (nearly every test module uses it; the thread fixtures below need it)


# Tests that use these fixtures talk over DDS or start processes: ros_domain_id (directly or through
# ros_context, ros_node, processes, rig) and test_sim_generate's two_runs (two generator processes). They
# get the `integration` marker, which `make test-fast` leaves out. Tests that start processes or run whole
# simulated episodes without such a fixture carry the marker themselves.
INTEGRATION_FIXTURES = {'ros_domain_id', 'two_runs'}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if INTEGRATION_FIXTURES & set(getattr(item, 'fixturenames', ())):
            item.add_marker(pytest.mark.integration)


@pytest.fixture(autouse=True)
def _torch_threads_restored():
    """Puts torch's global intra-op thread count back after each test, so that code under test that sets
    it (evaluate, a node's set-up) does not change the numbers of the tests that follow."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope='module')
def torch_single_thread():
    """torch on one intra-op thread for a module (``pytestmark = pytest.mark.usefixtures(...)``), then
    the previous count again."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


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
    nodes, done, errors = [], threading.Event(), []   # errors: the first few callbacks' exceptions, and a count
    raised = [0]

    def spin():
        # A callback that raises must not end the spinning silently: every later message would be lost.
        while not done.is_set() and ros_context.ok():
            try:
                executor.spin_once(timeout_sec=0.05)
            except Exception as exc:  # noqa: BLE001  (reported at the end of the test)
                if done.is_set() or not ros_context.ok():
                    break
                raised[0] += 1
                if len(errors) < 5:
                    errors.append(repr(exc))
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
    assert not errors, f'{raised[0]} callbacks of the test\'s own nodes raised, first: {errors[0]}'


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == 'call':
        item.call_failed = report.failed


@pytest.fixture
def processes(ros_domain_id, request):
    """ProcessFactory whose children inherit this test's ROS domain; leftovers are stopped. When the test
    failed, the children's last output lines go to the test's report ("Captured stdout teardown")."""
    # PYTHONFAULTHANDLER: a child that dies of a signal (SIGSEGV) prints its Python stack into its output.
    factory = ProcessFactory(env=dict(os.environ, PYTHONUNBUFFERED='1', PYTHONFAULTHANDLER='1'))
    yield factory
    factory.cleanup()
    if getattr(request.node, 'call_failed', False):
        print(factory.report())
