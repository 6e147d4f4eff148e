"""Helpers for the node-level tests (test_nodes_*, test_faults_*, test_demo): starting package nodes as
real processes on the test's ROS domain, collecting messages, making an untrained checkpoint."""
import dataclasses
import json
import threading
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header, String

from garment_insertion_ros.nodes.episode_monitor import EpisodeMonitor, unsafe_targets
from garment_insertion_ros.nodes.processes import ros_args
from garment_insertion_ros.ros.pointcloud import xyz_to_pointcloud2
from garment_insertion_ros.ros.poses import positions_to_pose_array
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos
from helpers.polling import wait_until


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



# --- a stand-in robot and perception in the test process -----------------------------------------------

def cylinder_body(centre=(0.6, 0.0, 0.2), radius=0.04, height=0.4, count=400, seed=0):
    """Uniform points on a vertical cylinder's side and top (an arm- or neck-like body), (count, 3)."""
    rng = np.random.default_rng(seed)
    angles = rng.uniform(0, 2 * np.pi, count)
    z = rng.uniform(-height / 2, height / 2, count)
    points = np.stack([radius * np.cos(angles), radius * np.sin(angles), z], axis=1)
    top = rng.random(count) < 0.1
    r = radius * np.sqrt(rng.random(top.sum()))
    points[top] = np.stack([r * np.cos(angles[top]), r * np.sin(angles[top]), np.full(top.sum(), height / 2)], 1)
    return points + np.asarray(centre)


class RigWorld:
    """Grippers that move towards each /bimanual_target at ``speed`` m/s, an opening ring that follows
    their mean displacement, and a cylinder body: published like perception and the robot would, at
    ``rate_hz``. ``publish_opening`` / ``follow`` switch the camera stream and the arm motion off."""

    SCALE = 0.1
    CENTRE = np.array([0.6, 0.0, 0.2])

    def __init__(self, node, rate_hz=20.0, speed=0.05, ring_height=0.6, points=40):
        angles = np.linspace(0, 2 * np.pi, points, endpoint=False)
        self.opening = np.stack([self.SCALE * np.cos(angles), self.SCALE * np.sin(angles),
                                 np.full(points, ring_height - self.CENTRE[2])], axis=1) + self.CENTRE
        self.grippers = self.opening[[0, points // 2]].copy()
        self.goal = self.grippers.copy()
        self.body = cylinder_body(tuple(self.CENTRE))
        self.speed, self.period = speed, 1.0 / rate_hz
        self.publish_opening = True
        self.publish_body = True
        self.follow = True
        self.confirm_halts = True
        self.targets = Collector(node, PoseArray, '/bimanual_target', command_qos(depth=100))
        node.create_subscription(PoseArray, '/bimanual_target', self._on_target, command_qos(depth=100))
        # a halt stops the arms where they are and is confirmed on a latched motion status, as the robot does
        self.halts = Collector(node, String, '/robot/halt', command_qos(depth=100))
        node.create_subscription(String, '/robot/halt', self._on_halt, command_qos(depth=100))
        self.heartbeats = Collector(node, Header, '/robot/heartbeat', command_qos(depth=100))
        self.motion_pub = node.create_publisher(String, '/robot/motion_status', latched_qos())
        self.node = node
        self.opening_pub = node.create_publisher(PointCloud2, '/perception/opening_points', sensor_data_qos())
        self.body_pub = node.create_publisher(PointCloud2, '/perception/body_points', latched_qos())
        self.ee_pub = node.create_publisher(PoseArray, '/ee_poses', sensor_data_qos())
        self.body_pub.publish(xyz_to_pointcloud2(self.body.astype(np.float32), 'base'))
        self.lock = threading.Lock()
        node.create_timer(self.period, self._tick)

    def task_parameters(self):
        top = self.CENTRE + [0.0, 0.0, 0.2]
        return {'axis_origin': '[%f, %f, %f]' % tuple(top), 'axis_direction': '[0.0, 0.0, -1.0]',
                'target_depth': 0.35, 'scale': self.SCALE, 'step_budget': 200}

    def _on_target(self, msg):
        with self.lock:
            self.goal = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
        self.motion_pub.publish(String(data=json.dumps({'phase': 'moving', 'halted': False})))

    def _on_halt(self, msg):
        with self.lock:
            self.goal = self.grippers.copy()
        if self.confirm_halts:
            self.motion_pub.publish(String(data=json.dumps({'phase': 'idle', 'halted': True,
                                                            'halt_reason': msg.data})))

    def _tick(self):
        with self.lock:
            if self.follow:
                step = self.goal - self.grippers
                distance = np.linalg.norm(step, axis=1, keepdims=True)
                move = np.where(distance > self.speed * self.period, step / np.maximum(distance, 1e-12)
                                * self.speed * self.period, step)
                self.grippers = self.grippers + move
                self.opening = self.opening + move.mean(axis=0)
            grippers, opening = self.grippers.copy(), self.opening.copy()
        stamp = self.node.get_clock().now().to_msg()
        self.ee_pub.publish(pose_array(grippers))
        if self.publish_body:   # every frame, as perception's body tracking does (the planner's body_max_age_s)
            self.body_pub.publish(xyz_to_pointcloud2(self.body.astype(np.float32), 'base', stamp))
        if self.publish_opening:
            self.opening_pub.publish(xyz_to_pointcloud2(opening.astype(np.float32), 'base', stamp))


def pose_array(positions, frame_id='base'):
    return positions_to_pose_array(positions, frame_id)


def guard_limits_for(scale, scenario=None):
    """The planner's guard limits as a function of the body cloud (config/control.yaml's guard section,
    with the scenario's own gripper distance limit where its scene sets one)."""
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.context import safety_limits, task_safety_limits
    guard = load_control_config()['guard']
    if scenario is None:
        return lambda body: safety_limits(guard, scale, body)
    from garment_insertion_ros.control.task_parameters import scenario_task
    task = scenario_task(scenario)
    assert task.scale == scale, f'scale {scale} is not the scenario {scenario!r} scale {task.scale}'
    return lambda body: task_safety_limits(guard, task, body)   # as the planner builds them


# --- driving mpc_node against the rig ----------------------------------------------------------------

CYCLE_S = 0.1  # control_rate_hz 10
ARRIVAL = 0.005


@pytest.fixture
def rig(ros_node):
    """A RigWorld with an EpisodeMonitor attached (fixture: import it into the test module)."""
    node = ros_node('fault_rig')
    world = RigWorld(node)
    world.monitor = EpisodeMonitor(node, record_openings=False)
    return world


def start_planner(processes, rig, **parameters):
    # The rig reports halts on robot/motion_status, never that it settled: the planner uses the arrival +
    # settle_time rule.
    params = dict(rig.task_parameters(), controller='visual_feedback', control_rate_hz=1.0 / CYCLE_S,
                  arrival_tolerance=ARRIVAL, wait_for_robot_settled=False)
    params.update(parameters)
    return start_node(processes, 'mpc_node', params)


def assert_all_targets_safe(rig):
    # Checked against the rig's true body: a garbage body on the topic is not where the body is.
    records = [dataclasses.replace(r, body=rig.body) for r in rig.monitor.targets_since(0.0)]
    unsafe = unsafe_targets(records, guard_limits_for(rig.SCALE), slack=ARRIVAL + 1e-4)
    assert unsafe == [], f'{len(unsafe)} of {len(records)} published targets break a guard rule: {unsafe[:5]}'
    return len(records)


def wait_state(rig, state, timeout_s, reason_part=None):
    def matches(monitor):
        status = monitor.state()
        return status.get('state') == state and (reason_part is None or reason_part in (status.get('hold_reason') or ''))
    status = rig.monitor.wait_for(matches, timeout_s)
    assert status, f'planner never reached {state!r} ({reason_part!r}); last status {rig.monitor.state()}'
    return rig.monitor.state()


def wait_targets(rig, count, timeout_s):
    start = rig.monitor.target_count()
    wait_until(lambda: rig.monitor.target_count() >= start + count, timeout_s,
               message=f'{count} more targets (status {rig.monitor.state()})')
