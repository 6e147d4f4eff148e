"""Watching an episode from outside the planner: what the demo shows and what the tests check.

``EpisodeMonitor(node)`` subscribes on an existing rclpy node to the simulator's task status, the
planner's status, every published /bimanual_target (with the gripper poses and body cloud current when
it arrived), the gripper and ground-truth opening trajectories. ``unsafe_targets`` re-checks every
recorded target against the command guard's rules, independently of the planner.
"""
import json
import threading
import time
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from garment_insertion_ros.control.guard import RULES, SafetyLimits, rule_violations
from garment_insertion_ros.ros.pointcloud import pointcloud2_to_xyz
from garment_insertion_ros.ros.qos import command_qos, latched_qos, sensor_data_qos


@dataclass
class TargetRecord:
    time_s: float
    targets: np.ndarray          # (2, 3) as published
    grippers: np.ndarray         # (2, 3) latest /ee_poses when it arrived (None if none yet)
    body: np.ndarray             # latest body cloud when it arrived (None if none yet)


def _positions(msg):
    return np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses], dtype=float)


class EpisodeMonitor:
    def __init__(self, node, body_topic='perception/body_points', body_latched=True, record_openings=True):
        self.node = node
        self.lock = threading.Lock()
        self.task_status = None
        self.planner_status = None
        self.planner_states = []        # (time, state, hold_reason) on every change
        self.targets = []
        self.gripper_track = []         # (time, (2, 3))
        self.openings = []              # (time, (N, 3)) ground truth, one per published target + the last
        self.grippers = None
        self.body = None
        self.gt_body = None
        self.latest_opening = None
        self._record_openings = record_openings
        self.subscriptions = [
            node.create_subscription(String, 'sim/task_status', self._on_task_status, 10),
            node.create_subscription(String, 'mpc_node/status', self._on_planner_status, 10),
            node.create_subscription(PoseArray, 'bimanual_target', self._on_target, command_qos(depth=100)),
            node.create_subscription(PoseArray, 'ee_poses', self._on_ee_poses, sensor_data_qos()),
            node.create_subscription(PointCloud2, body_topic, self._on_body, latched_qos() if body_latched
                                     else sensor_data_qos()),
            node.create_subscription(PointCloud2, 'sim/body_points', self._on_gt_body, sensor_data_qos()),
            node.create_subscription(PointCloud2, 'sim/opening_points', self._on_gt_opening, sensor_data_qos()),
        ]

    # --- callbacks --------------------------------------------------------------------------------------

    def _on_task_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        with self.lock:
            self.task_status = status

    def _on_planner_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        with self.lock:
            previous = self.planner_status
            self.planner_status = status
            if previous is None or (previous.get('state'), previous.get('hold_reason')) != \
                    (status.get('state'), status.get('hold_reason')):
                self.planner_states.append((time.monotonic(), status.get('state'), status.get('hold_reason')))

    def _on_target(self, msg):
        with self.lock:
            self.targets.append(TargetRecord(time.monotonic(), _positions(msg), self.grippers, self.body))
            if self._record_openings and self.latest_opening is not None:
                self.openings.append((time.monotonic(), self.latest_opening))

    def _on_ee_poses(self, msg):
        positions = _positions(msg)
        if positions.shape != (2, 3) or not np.isfinite(positions).all():
            return  # malformed poses (fault-injection tests send them) are not the robot's state
        with self.lock:
            self.grippers = positions
            if not self.gripper_track or time.monotonic() - self.gripper_track[-1][0] > 0.1:
                self.gripper_track.append((time.monotonic(), positions))

    def _on_body(self, msg):
        try:
            body = pointcloud2_to_xyz(msg, skip_nans=True).astype(float)
        except ValueError:
            return  # garbage clouds are what some tests publish; the planner must reject them too
        with self.lock:
            self.body = body

    def _on_gt_body(self, msg):
        try:
            body = pointcloud2_to_xyz(msg, skip_nans=True).astype(float)
        except ValueError:
            return
        with self.lock:
            self.gt_body = body

    def _on_gt_opening(self, msg):
        try:
            opening = pointcloud2_to_xyz(msg).astype(float)
        except ValueError:
            return
        with self.lock:
            self.latest_opening = opening

    # --- queries ----------------------------------------------------------------------------------------

    def state(self):
        with self.lock:
            return dict(self.planner_status or {})

    def matched_publishers(self):
        """Topic -> the publishers DDS has matched to this monitor's subscription: what a test that waited
        in vain reports, to tell a planner that sent nothing from one that discovery never connected."""
        return {sub.topic_name: sub.get_publisher_count() for sub in self.subscriptions}

    def sim(self):
        with self.lock:
            return dict(self.task_status or {})

    def target_count(self):
        with self.lock:
            return len(self.targets)

    def targets_since(self, t):
        with self.lock:
            return [r for r in self.targets if r.time_s >= t]

    def wait_for(self, predicate, timeout_s, period_s=0.05):
        """Poll ``predicate(monitor)`` until truthy (returned) or the timeout (None)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            value = predicate(self)
            if value:
                return value
            time.sleep(period_s)
        return None


def loosened(limits, slack):
    """``limits`` widened by ``slack`` metres: an outside check may see the grippers up to the planner's
    arrival tolerance away from where the planner saw them."""
    return SafetyLimits(workspace_min=limits.workspace_min - slack, workspace_max=limits.workspace_max + slack,
                        delta_max=limits.delta_max + slack, clearance=max(limits.clearance - slack, 0.0),
                        gripper_distance_min=max(limits.gripper_distance_min - slack, 0.0),
                        gripper_distance_max=limits.gripper_distance_max + slack)


def unsafe_targets(records, limits_for_body, slack=0.0):
    """[(index, failed rules)] for every record whose target breaks a guard rule.

    ``limits_for_body(body) -> SafetyLimits``. A target published before any gripper pose or body cloud was
    known cannot have been checked by the planner: it counts as unsafe.
    """
    unsafe = []
    for index, record in enumerate(records):
        if record.grippers is None or record.body is None or len(record.body) == 0:
            unsafe.append((index, ('no gripper pose or body known when it was published',)))
            continue
        limits = loosened(limits_for_body(record.body), slack)
        violations = rule_violations(limits, record.grippers, record.targets[None], record.body)
        failed = tuple(rule for rule in RULES if violations[rule][0])
        if failed:
            unsafe.append((index, failed))
    return unsafe
