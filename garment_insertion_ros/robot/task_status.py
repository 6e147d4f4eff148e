"""Task progress from the simulator's ground truth: depth reached, coverage, success.

Uses control/success.py's SuccessRule (the rule the closed-loop evaluation uses) in the simulator's
normalised units; depths are reported in metres at the scene scale as well. A move that passed the scene's
strain limit is classified like control/episode.py does (``strain_failure``): ``blowup`` only for a real
explosion, else ``caught_on_body`` or ``overstretched``.
"""
import numpy as np

from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.episode import classify_strain_failure
from garment_insertion_ros.control.interface import Task
from garment_insertion_ros.control.success import SuccessRule


class TaskMonitor:
    def __init__(self, axis_origin, axis_direction, target_depth, scale_m, body_points, success_section=None):
        self.task = Task(axis_origin=np.asarray(axis_origin, float), axis_direction=np.asarray(axis_direction, float),
                         target_depth=float(target_depth), scale=1.0)
        self.scale_m = float(scale_m)
        section = success_section if success_section is not None else load_control_config()['success']
        self.rule = SuccessRule(self.task, body_points, section)

    def assess(self, opening_points):
        """A JSON-ready dict for the opening (N_o, 3) in normalised simulator units."""
        opening = np.asarray(opening_points, float)
        if opening.size == 0 or not np.all(np.isfinite(opening)):
            return {'depth_m': None, 'depth_quantile_m': None, 'target_depth_m': self.task.target_depth * self.scale_m,
                    'coverage': 0.0, 'depth_reached': False, 'success': False, 'touching': False}
        assessment = self.rule.assess(opening)
        mean_depth = float(np.mean(self.task.frame.depth(opening)))
        return {'depth_m': mean_depth * self.scale_m,
                'depth_quantile_m': assessment.depth_quantile * self.scale_m,
                'target_depth_m': self.task.target_depth * self.scale_m,
                'coverage': round(assessment.coverage, 4),
                'depth_reached': assessment.depth_reached,
                'success': assessment.success,
                'touching': assessment.touching}

    def strain_failure(self, max_strain, opening_points):
        """(failure, detail) for a move flagged by the simulator's strain limit: ``blowup`` (non-finite
        opening or strain >= control.episode.EXPLOSION_STRAIN), ``caught_on_body`` (touching the body) or
        ``overstretched``."""
        return strain_failure(max_strain, opening_points, self.rule)


def strain_failure(max_strain, opening_points, rule=None):
    """control/episode.py's classification of a strain-limit flag; without a SuccessRule the contact with
    the body is unknown and counts as not touching."""
    opening = np.asarray(opening_points, float)
    if opening.size == 0 or not np.all(np.isfinite(opening)):
        return 'blowup', 'simulator blow-up (non-finite opening)'
    touching = rule is not None and rule.assess(opening).touching
    return classify_strain_failure(max_strain, touching)
