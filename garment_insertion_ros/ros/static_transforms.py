"""The camera's pose in the robot's base frame from a bag's ``/tf_static``, for perception_node's ``camera/pose``.

tf2 is not on PyPI, so perception_node takes the camera's static mounting as a latched PoseStamped. A bag from a
robot holds it as ``/tf_static`` (tf2_msgs/TFMessage: the URDF's fixed joints from robot_state_publisher, the
camera driver's own frames). ``StaticTransforms`` collects those transforms (parent -> child, the last one
given for a child wins, as in tf2) and composes the chain between any two frames of one tree.
"""
import numpy as np

from garment_insertion_ros.sim.geometry import quat_to_matrix

STATIC_TOPIC = '/tf_static'


class TransformError(LookupError):
    """The two frames are not connected by the static transforms, or a transform is malformed."""


class StaticTransforms:
    def __init__(self):
        self._parent = {}     # child frame -> (parent frame, 4x4 parent_T_child)

    def add(self, parent, child, translation, rotation_xyzw):
        """One geometry_msgs/TransformStamped's parent and child frames, translation and rotation."""
        t, q = np.asarray(translation, float), np.asarray(rotation_xyzw, float)
        norm = np.linalg.norm(q)
        if not (np.isfinite(t).all() and np.isfinite(q).all()) or norm < 1e-9:
            raise TransformError(f'static transform {parent} -> {child} must be finite with a non-zero '
                                 f'quaternion, got translation {t.tolist()} rotation {q.tolist()}')
        if not parent or not child or parent == child:
            raise TransformError(f"static transform from '{parent}' to '{child}': two different frames needed")
        matrix = np.eye(4)
        matrix[:3, :3], matrix[:3, 3] = quat_to_matrix(q / norm), t
        self._parent[child.lstrip('/')] = (parent.lstrip('/'), matrix)

    def add_message(self, msg):
        """Every transform of a (deserialized) tf2_msgs/TFMessage."""
        for stamped in msg.transforms:
            t, r = stamped.transform.translation, stamped.transform.rotation
            self.add(stamped.header.frame_id, stamped.child_frame_id, (t.x, t.y, t.z), (r.x, r.y, r.z, r.w))

    @property
    def frames(self):
        return sorted(set(self._parent) | {parent for parent, _ in self._parent.values()})

    def lookup(self, target, source):
        """4x4 target_T_source (a point in ``source`` coordinates -> ``target``), as tf2's lookupTransform."""
        target_root, root_T_target = self._to_root(target.lstrip('/'))
        source_root, root_T_source = self._to_root(source.lstrip('/'))
        if target_root != source_root:
            raise TransformError(f"no static transforms connect '{target}' and '{source}' (frames in "
                                 f"{STATIC_TOPIC}: {', '.join(self.frames) or 'none'})")
        return np.linalg.inv(root_T_target) @ root_T_source

    def _to_root(self, frame):
        """(root frame of ``frame``'s tree, root_T_frame)."""
        if frame not in self.frames:
            raise TransformError(f"frame '{frame}' is not in {STATIC_TOPIC} (frames: "
                                 f"{', '.join(self.frames) or 'none'})")
        matrix, seen = np.eye(4), {frame}
        while frame in self._parent:
            frame, parent_T_child = self._parent[frame]
            if frame in seen:
                raise TransformError(f"the static transforms form a loop through '{frame}'")
            seen.add(frame)
            matrix = parent_T_child @ matrix
        return frame, matrix
