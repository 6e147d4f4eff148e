"""Success rule and failure reasons of a closed-loop insertion trial (computed from the ground-truth
opening and body with the cost code the MPC uses).

Success, checked after every executed command within the step budget - both must hold:
1. enclosed: the opening, projected on the plane perpendicular to the body axis, encloses at least
   ``coverage_threshold`` of the body's cross-section at the target level (the body band of
   ``slice_thickness`` just above the target depth: the ears' level of the head, the wrist of the hand), and
2. deep enough: the ``depth_quantile`` quantile of the opening points' depths is at least
   target_depth - depth_tolerance (nearly all of the opening has come down to the target, not one edge).

Failure reasons, first that applies:
- ``blowup``: the simulator exploded (non-finite opening, or strain >= 100 %);
- ``caught_on_body`` / ``overstretched``: the simulator flagged a move because the cloth passed the scene's
  strain limit - while touching the body (caught and pulled), or away from it (pulled apart);
- ``unsafe``: the command guard refused the last of ``evaluation.max_consecutive_holds`` holds in a row
  (a refused target is never executed; control/episode.py);
- ``body_moving``: the body moved too fast for the robot to go on for ``motion.max_hold_s`` (control/motion.py);
- ``robot_refused``: the robot refused that many targets in a row (the ROS planner only);
- ``robot_unresponsive``: the robot never reported the last target (the ROS planner in lock-step only);
- ``perception_lost``: perception refused more than ``evaluation.max_lost_frames`` camera frames in a row
  while the planner needed an opening;
- ``caught_on_body``: out of steps (or holding) with part of the opening touching the body
  (within ``contact_distance``) while the opening has not come down to the target depth;
- ``step_budget``: out of steps (or holding) otherwise (e.g. never aligned, or slid past the body).
"""
from dataclasses import dataclass

import numpy as np

from garment_insertion_ros.control.costs import coverage_fraction
from garment_insertion_ros.control.cross_section import body_cross_section

FAILURE_REASONS = ('blowup', 'unsafe', 'caught_on_body', 'overstretched', 'step_budget', 'body_moving',
                   'robot_refused', 'robot_unresponsive', 'perception_lost')


@dataclass(frozen=True)
class Assessment:
    success: bool
    coverage: float          # share of the target-level cross-section enclosed
    depth_reached: bool
    depth_quantile: float    # the opening's depth quantile used by the rule
    touching: bool           # some opening point within contact distance of the body


class SuccessRule:

    def __init__(self, task, body_points, section):
        self.task = task
        self.coverage_threshold = float(section['coverage_threshold'])
        self.depth_tolerance = float(section['depth_tolerance']) * task.scale
        self.quantile = float(section['depth_quantile'])
        self.contact_distance = float(section['contact_distance']) * task.scale
        # a camera's opening may sit this far (normalised) outside the true one: only the cross-section that
        # far inside it counts as enclosed (0 for the ground truth; EpisodeRules sets it for a perceived one)
        self.inset = float(section.get('opening_inset', 0.0)) * task.scale
        self.body = np.asarray(body_points, dtype=np.float64)
        thickness = float(section['slice_thickness']) * task.scale
        self.cross_section = body_cross_section(self.body, task.frame, max_depth=task.target_depth,
                                                min_depth=task.target_depth - thickness)

    def assess(self, opening):
        opening = np.asarray(opening, dtype=np.float64)
        coverage = float(coverage_fraction(opening, self.cross_section, inset=self.inset)[0])
        depth_q = float(np.quantile(self.task.frame.depth(opening), self.quantile))
        depth_reached = depth_q >= self.task.target_depth - self.depth_tolerance
        gaps = np.sqrt(((opening[:, None, :] - self.body[None]) ** 2).sum(-1)).min()
        return Assessment(success=bool(coverage >= self.coverage_threshold and depth_reached),
                          coverage=coverage, depth_reached=bool(depth_reached), depth_quantile=depth_q,
                          touching=bool(gaps <= self.contact_distance))

    def failure_reason(self, assessment):
        """Why an episode that ran out of steps (or stopped on holds) failed: caught_on_body or step_budget."""
        if assessment.touching and not assessment.depth_reached:
            return 'caught_on_body'
        return 'step_budget'
