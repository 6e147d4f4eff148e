"""A sphere for a head, 0.6 m in front of a 320 x 240 camera, over a floor: the body cloud's tests' scene."""
import numpy as np

from garment_insertion_ros.perception import PerceptionConfig
from garment_insertion_ros.perception.synthetic import FlatRing, Sphere, render

DISTANCE, RADIUS, EXTENT = 0.6, 0.09, 0.15
PIXEL = DISTANCE / 277.0   # footprint of one 320x240 pixel (fx = 277) at the head: about 2.2 mm
# Seen from the camera, a sphere's silhouette is the circle where the rays touch it:
SILHOUETTE_Z = DISTANCE - RADIUS ** 2 / DISTANCE
SILHOUETTE_RADIUS = RADIUS * np.sqrt(1 - (RADIUS / DISTANCE) ** 2)


def body_config(**body):
    """The silhouette model alone (the seen surface left out), unless a test asks for it."""
    values = {'depth_range_m': [0.3, 0.9], 'depth_extent_m': EXTENT, 'include_visible_surface': False} | body
    return PerceptionConfig.from_yaml(overrides={'body': values})


def head_scene(*extra):
    floor = FlatRing(centre=(0.0, 0.0, 1.2), outer=(3.0, 3.0), inner=None, colour=(120, 120, 120))
    return render([Sphere((0.0, 0.0, DISTANCE), RADIUS), floor, *extra], depth_noise_std=0.0005)
