"""Perception core (Sec. VII-B): RGB-D frame -> ordered garment-opening points and body points.

Pure numpy / OpenCV / Open3D, no rclpy; the perception node wraps :class:`PerceptionPipeline`.
"""
from .config import PerceptionConfig
from .errors import BodyNotFound, InputError, OpeningNotFound, PerceptionError
from .geometry import Intrinsics, transform_points
from .pipeline import OpeningTracker, PerceptionPipeline, PerceptionResult

__all__ = ['PerceptionConfig', 'PerceptionPipeline', 'PerceptionResult', 'OpeningTracker', 'Intrinsics',
           'transform_points', 'PerceptionError', 'InputError', 'OpeningNotFound', 'BodyNotFound']
