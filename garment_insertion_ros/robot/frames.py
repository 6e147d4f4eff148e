"""The cloth simulator's world (normalised units, opening radius 1) placed in the robot ``base`` frame.

``p_base = origin_in_base + scale * p_sim``: the simulator's axes are parallel to the base axes (both
z up, REP 103), ``scale`` is the scene's real opening radius in metres and ``origin_in_base`` (metres)
is where the simulator's origin sits in front of the robot, chosen so that the scene is within reach
(``default_scene_origin``; the fake robot's ``scene_origin_in_base`` parameter overrides it).
"""
import numpy as np

# Where the middle of a scene's dressing motion goes in the base frame: 0.65 m in front of Baxter's base,
# 0.1 m above it, between the arms, where both arms reach comfortably with elbows bent.
DRESSING_POINT_IN_BASE = (0.65, 0.0, 0.1)


def default_scene_origin(scene):
    """The scene origin (m, base frame) that puts the midpoint between the grippers' start centre and the
    task's target point (axis origin + target depth along the axis) at DRESSING_POINT_IN_BASE."""
    start = np.asarray(scene.grippers.centre, float)
    task = scene.task
    target = np.asarray(task.axis_origin, float) + float(task.target_depth) * np.asarray(task.axis_direction, float)
    return np.asarray(DRESSING_POINT_IN_BASE) - float(scene.scale) * (start + target) / 2.0


def scene_frame_for(scene, origin_in_base=None):
    """The SceneFrame of ``scene``: at ``origin_in_base`` (m) or, when None/empty, the default placement."""
    if origin_in_base is None or len(origin_in_base) == 0:
        origin_in_base = default_scene_origin(scene)
    return SceneFrame(scene.scale, origin_in_base)


class SceneFrame:
    def __init__(self, scale, origin_in_base):
        scale = float(scale)
        origin = np.asarray(origin_in_base, float).reshape(3)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f'scene scale must be a positive number of metres, got {scale}')
        if not np.all(np.isfinite(origin)):
            raise ValueError(f'scene origin must be finite, got {origin.tolist()}')
        self.scale = scale
        self.origin_in_base = origin

    def points_to_base(self, points_sim):
        """(..., 3) normalised simulator points -> metres in the base frame."""
        return self.origin_in_base + self.scale * np.asarray(points_sim, float)

    def points_to_sim(self, points_base):
        """(..., 3) metres in the base frame -> normalised simulator points."""
        return (np.asarray(points_base, float) - self.origin_in_base) / self.scale

    def vectors_to_base(self, vectors_sim):
        """Directions are unchanged (the axes are parallel); lengths scale by ``scale``."""
        return np.asarray(vectors_sim, float).copy()

    def transform_to_base(self, sim_T_frame, translation_in_metres=False):
        """A 4x4 pose in the simulator world -> the same pose in the base frame (rotation unchanged)."""
        pose = np.array(sim_T_frame, float).reshape(4, 4)
        translation = pose[:3, 3] if translation_in_metres else self.scale * pose[:3, 3]
        pose[:3, 3] = self.origin_in_base + translation
        return pose

