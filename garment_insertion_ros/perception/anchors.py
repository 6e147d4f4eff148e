"""The grippers as anchors of the opening's ordering: the robot's stamped gripper positions (base frame) and
the opening indices they hold, turned into the ``anchors`` of ``PerceptionPipeline.process`` for one frame.

The indices are chosen on the first frame after a body capture (the opening points nearest the grippers) and
kept until the next capture, so that a frame's ordering depends on that frame and the grippers, not on which
earlier frames came in.
"""
import collections

import numpy as np

from garment_insertion_ros.perception.geometry import transform_points
from garment_insertion_ros.perception.ordering import nearest_indices


class GripperAnchors:
    def __init__(self, enabled=True, history=100):
        self.enabled = bool(enabled)
        self._poses = collections.deque(maxlen=history)   # (stamp ns, (G, 3) base)
        self.indices = None                                # opening indices of the grasped points

    def add(self, stamp_ns, positions):
        self._poses.append((int(stamp_ns), np.asarray(positions, np.float64)))

    def forget_indices(self):
        """After a body capture: the next frame chooses them again."""
        self.indices = None

    def positions_at(self, stamp_ns):
        """The gripper positions (base) stamped last at or before ``stamp_ns`` (else the oldest known; None
        before any): the robot publishes its poses before the camera frame of the same state."""
        if not self._poses:
            return None
        chosen = self._poses[0][1]
        for stamp, positions in self._poses:
            if stamp > stamp_ns:
                break
            chosen = positions
        return chosen

    def in_camera(self, stamp_ns, base_T_camera):
        """The gripper positions in the camera frame for a frame stamped ``stamp_ns``, or None (no gripper
        pose or no camera pose yet)."""
        positions = self.positions_at(stamp_ns)
        if positions is None or base_T_camera is None:
            return None
        return transform_points(positions, np.linalg.inv(base_T_camera))

    def anchors(self, stamp_ns, base_T_camera):
        """(indices, camera-frame positions) for the pipeline, or None (off, no indices yet, or no poses)."""
        if not self.enabled or self.indices is None:
            return None
        grippers = self.in_camera(stamp_ns, base_T_camera)
        return None if grippers is None else (self.indices, grippers)

    def choose_indices(self, opening_camera, stamp_ns, base_T_camera):
        """On the first frame after a capture: the indices of the opening points nearest the grippers."""
        if not self.enabled or self.indices is not None:
            return
        grippers = self.in_camera(stamp_ns, base_T_camera)
        if grippers is not None:
            self.indices = nearest_indices(opening_camera, grippers)
