"""Visual feedback baseline of Sec. VII-B (after [12]); the centroid-cost MPC baseline is
``MPCController(cost='centroid')`` in mpc.py.

Two phases:
1. align: project the body's cross-section samples and the observed opening on the plane perpendicular to
   the axis; the feedback is the mean of the samples outside the opening polygon. Both grippers translate
   in that plane by gain * (1 - coverage) * (feedback - opening centroid), at most delta per decision. The
   (1 - coverage) factor makes it a proportional controller: the mean of the outside points sits at the
   body's edge however few they are, so without it the opening overshoots back and forth.
2. once the coverage (share of samples inside the opening) reaches the task's threshold: a straight line
   along the axis to the goal depth (target depth + an overshoot, measured at the grippers' mean depth),
   delta per decision; the controller never returns to phase 1 (as described in the paper).
A step that breaks a guard rule is halved up to three times; if none is safe the controller holds.
"""
import numpy as np

from garment_insertion_ros.control.context import BodyContextCache
from garment_insertion_ros.control.guard import safe_mask
from garment_insertion_ros.control.interface import Controller, Decision, step_length
from garment_insertion_ros.control.polygon import points_in_polygons

ALIGN, DESCEND = 'align', 'descend'
_STEP_SHRINKS = (1.0, 0.5, 0.25, 0.125)


def coverage_threshold_for(section, task_name):
    """The per-task coverage threshold (``coverage_threshold`` maps scenario names to values)."""
    thresholds = section['coverage_threshold']
    if not isinstance(thresholds, dict):
        return float(thresholds)
    return float(thresholds.get(task_name, thresholds['default']))


class VisualFeedbackController(Controller):
    name = 'visual_feedback'

    def __init__(self, task, config):
        section = config['visual_feedback']
        super().__init__(task, section)
        self.delta = step_length(task, section, config['guard'], self.name) * task.scale
        self.gain = float(section['gain'])
        self.goal_depth = task.target_depth + float(section['depth_overshoot']) * task.scale
        self.threshold = coverage_threshold_for(section, task.name)
        self.bodies = BodyContextCache(task, config['guard'], section.get('cross_section_samples', 300))
        self.phase = ALIGN

    def reset(self, seed=None):
        self.phase = ALIGN

    def _displacement(self, obs, cross_section):
        frame = self.task.frame
        polygon = frame.project(obs.opening)[None]
        inside = points_in_polygons(polygon, cross_section.samples)[0]
        coverage = float(inside.mean())
        if self.phase == ALIGN and coverage >= self.threshold:
            self.phase = DESCEND
        if self.phase == ALIGN:
            feedback = cross_section.samples[~inside].mean(axis=0)
            error = feedback - polygon[0].mean(axis=0)
            step = self.gain * (1.0 - coverage) * error
            length = np.linalg.norm(step)
            if length > self.delta:
                step *= self.delta / length
            return frame.planar_vector(step), coverage
        remaining = self.goal_depth - float(frame.depth(obs.grippers).mean())
        return min(self.delta, max(remaining, 0.0)) * frame.direction, coverage

    def act(self, obs):
        context = self.bodies.get(obs.body, obs.extra_clearance, obs.sample_gap)
        displacement, coverage = self._displacement(obs, context.cross_section)
        info = {'phase': self.phase, 'coverage': coverage}
        if np.linalg.norm(displacement) < 1e-9 * self.task.scale:
            return Decision(None, dict(info, reason='goal depth reached' if self.phase == DESCEND
                                       else 'aligned: no displacement'))
        for shrink in _STEP_SHRINKS:
            targets = obs.grippers + shrink * displacement[None]
            if safe_mask(context.limits, obs.grippers, targets[None], obs.body)[0]:
                return Decision(targets, dict(info, step_scale=shrink))
        return Decision(None, dict(info, reason='every step towards the feedback breaks a guard rule'))
