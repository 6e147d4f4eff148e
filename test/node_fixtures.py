"""Helpers for the node-level tests (test_nodes_*, test_faults_*, test_demo): starting package nodes as
real processes on the test's ROS domain, collecting messages, making an untrained checkpoint."""
import sys
import threading
import time

from garment_insertion_ros.nodes.processes import ros_args


def start_node(processes, module, parameters=None, remaps=None):
    """``python -m garment_insertion_ros.nodes.<module> --ros-args -p ...`` through the conftest factory."""
    return processes.python('-m', f'garment_insertion_ros.nodes.{module}', *ros_args(parameters, remaps))


class Collector:
    """Every message on a topic, with its arrival time (monotonic)."""

    def __init__(self, node, msg_type, topic, qos):
        self.messages = []
        self.times = []
        self._lock = threading.Lock()
        node.create_subscription(msg_type, topic, self._on_message, qos)

    def _on_message(self, msg):
        with self._lock:
            self.messages.append(msg)
            self.times.append(time.monotonic())

    def count(self):
        with self._lock:
            return len(self.messages)

    def last(self):
        with self._lock:
            return self.messages[-1] if self.messages else None

    def matching(self, predicate):
        with self._lock:
            return [m for m in self.messages if predicate(m)]


def untrained_checkpoint(path):
    """An ARGCN checkpoint with random weights (the plumbing needs a loadable model, not a good one)."""
    import torch

    from garment_insertion_ros.dynamics.checkpoint import save_checkpoint
    from garment_insertion_ros.dynamics.config import load_config, model_config
    from garment_insertion_ros.dynamics.models import build_model

    torch.manual_seed(0)
    config = model_config(load_config(), 'argcn')
    model = build_model('argcn', config['architecture'])
    save_checkpoint(str(path), {'model': 'argcn', 'config': config, 'state_dict': model.state_dict()})
    return path


def call_service(node, srv_type, name, request, timeout_s=20.0):
    """Call a service from a node spun by another thread; the response, or AssertionError on timeout."""
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout_s):
        raise AssertionError(f'service {name} not available within {timeout_s} s')
    future = client.call_async(request)
    deadline = time.monotonic() + timeout_s
    while not future.done():
        if time.monotonic() > deadline:
            raise AssertionError(f'service {name} did not answer within {timeout_s} s')
        time.sleep(0.02)
    return future.result()


PYTHON = sys.executable
