"""Everything a controller derives from the (static) body cloud, computed once per body: its cross-section
for the costs and the safety limits whose workspace may be placed around it."""
from dataclasses import dataclass, replace

import numpy as np

from garment_insertion_ros.control.cross_section import body_cross_section
from garment_insertion_ros.control.guard import SafetyLimits, finite_body


def guard_config_for(guard_config, task):
    """The ``guard`` config section with the task's gripper distance range.

    With a garment (``task.permitted_strain`` > 0) the range follows from it: the grasped points are a rest
    diameter apart on the relaxed opening, and may be pulled at most ``1 + grasp_stretch`` times that apart
    (the permitted strain unless the garment says less: a gown 2.4 radii, a stiff ring 2.3, an elastic
    scarf 3.0) or pushed to ``garment_distance_min`` times it together. The task's explicit ``gripper_distance_max`` wins over both; without either, the
    config's fixed range applies."""
    config = dict(guard_config)
    if task.permitted_strain > 0:
        diameter = 2.0 * float(task.rest_radius)
        config['gripper_distance_min'] = float(guard_config['garment_distance_min']) * diameter
        stretch = float(task.grasp_stretch) if task.grasp_stretch > 0 else float(task.permitted_strain)
        config['gripper_distance_max'] = diameter * (1.0 + stretch)
    if task.gripper_distance_max > 0:
        config['gripper_distance_max'] = float(task.gripper_distance_max)
    return config


def task_safety_limits(guard_config, task, body_points=None):
    """SafetyLimits for ``task``: its scale, and its own gripper distance limit where it sets one."""
    return safety_limits(guard_config_for(guard_config, task), task.scale, body_points)


def move_reach(guard_config, scale):
    """How near one guarded move can bring a gripper to a body point it keeps its clearance from: the longest
    move plus the clearance (times ``scale``); a point farther from the gripper is out of its reach."""
    return (float(guard_config['delta_max']) + float(guard_config['clearance'])) * scale


def safety_limits(guard_config, scale, body_points=None):
    """SafetyLimits from the ``guard`` config section; lengths there are normalised, times ``scale``.

    The workspace is the explicit ``workspace_box`` (already in cloud units) or, without one, the finite body
    cloud's bounding box grown by ``workspace_margin``.
    """
    box = guard_config.get('workspace_box')
    if box is not None:
        lo, hi = np.asarray(box, dtype=np.float64).reshape(2, 3)
    else:
        body = finite_body(body_points if body_points is not None else np.zeros((0, 3)))
        if len(body) == 0:
            raise ValueError('guard.workspace_box is not set and there is no body cloud to place it around')
        margin = float(guard_config['workspace_margin']) * scale
        lo, hi = body.min(axis=0) - margin, body.max(axis=0) + margin
    return SafetyLimits(workspace_min=lo, workspace_max=hi,
                        delta_max=float(guard_config['delta_max']) * scale,
                        clearance=float(guard_config['clearance']) * scale,
                        gripper_distance_min=float(guard_config['gripper_distance_min']) * scale,
                        gripper_distance_max=float(guard_config['gripper_distance_max']) * scale)


@dataclass(frozen=True)
class BodyContext:
    body: np.ndarray
    cross_section: object
    limits: SafetyLimits


class BodyContextCache:
    """Recomputes the body context only when the body cloud changes (the paper's user is static)."""

    def __init__(self, task, guard_config, cross_section_samples=300):
        self.task = task
        self.guard_config = guard_config
        self.cross_section_samples = int(cross_section_samples)
        self._key = None
        self._context = None

    def get(self, body, extra_clearance=0.0, sample_gap=0.0):
        """The context of ``body``; its limits' clearance grown by ``extra_clearance`` (a moving body, a perceived
        cloud's error) and ``sample_gap`` (SafetyLimits.with_extra_clearance)."""
        key = (body.shape, hash(np.ascontiguousarray(body).tobytes()))
        if key != self._key:
            cross_section = body_cross_section(body, self.task.frame, max_depth=self.task.target_depth,
                                               target_samples=self.cross_section_samples)
            limits = task_safety_limits(self.guard_config, self.task, body)
            self._context = BodyContext(body, cross_section, limits)
            self._key = key
        if extra_clearance or sample_gap:
            return replace(self._context, limits=self._context.limits.with_extra_clearance(extra_clearance, sample_gap))
        return self._context
