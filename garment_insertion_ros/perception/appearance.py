"""What the things in front of the camera look like in the realistic test and bench frames: garment
colours and patterns (plain, striped, two-tone) with a fabric weave, skin tones, the yellow grippers and
a floor / wall behind the scene. Colours are 8-bit sRGB; patterns are functions of the cloth's own
coordinates (u around the opening in [0, 1), v across the band in [0, 1]), so a stripe stays on its
piece of cloth while the garment moves.
"""
from dataclasses import dataclass

import numpy as np

GRIPPER_RGB = (242, 204, 26)          # the sim's GRIPPER_COLOUR
BACKGROUND_RGB = (150, 140, 125)      # a beige-grey floor / wall
SKIN_TONES = ((224, 172, 140), (198, 134, 96), (141, 95, 66))   # light, medium, dark


@dataclass(frozen=True)
class GarmentLook:
    name: str
    colours: tuple                    # one RGB per part of the pattern
    pattern: str = 'plain'            # plain | striped (across the band, around the opening) | two_tone
    stripes: int = 12                 # stripe pairs around the opening

    def albedo(self, u, v, contrast=0.0):
        """(N, 3) float RGB at cloth coordinates ``u`` (around, [0, 1)) and ``v`` (across, [0, 1])."""
        u = np.asarray(u, np.float64) % 1.0
        v = np.asarray(v, np.float64)
        colours = np.asarray(self.colours, np.float64)
        if self.pattern == 'striped':
            part = np.floor(u * 2 * self.stripes).astype(int) % 2
        elif self.pattern == 'two_tone':
            part = (u >= 0.5).astype(int)
        else:
            part = np.zeros(len(u), int)
        base = colours[part % len(colours)]
        return base * weave(u, v, contrast)[:, None]


def weave(u, v, contrast):
    """Multiplicative fabric texture: a fine weave along and across the band plus slow shading."""
    if contrast <= 0:
        return np.ones(np.shape(u))
    fine = np.sin(2 * np.pi * 180 * u) * np.sin(2 * np.pi * 9 * v)
    slow = np.sin(2 * np.pi * 3 * u + 1.3)
    return 1.0 + contrast * (0.7 * fine + 0.3 * slow)


GARMENT_LOOKS = {
    'red': GarmentLook('red', ((217, 38, 26),)),                     # the sim's RING_COLOUR
    'blue': GarmentLook('blue', ((40, 80, 200),)),
    'green': GarmentLook('green', ((40, 150, 60),)),
    'striped': GarmentLook('striped', ((35, 70, 190), (232, 232, 226)), 'striped'),   # blue and white
    'two_tone': GarmentLook('two_tone', ((20, 140, 140), (140, 40, 150)), 'two_tone'),  # teal | purple
}
GARMENT_NAMES = tuple(GARMENT_LOOKS)


def garment_look(look):
    if isinstance(look, GarmentLook):
        return look
    if look not in GARMENT_LOOKS:
        raise ValueError(f"garment must be one of {', '.join(GARMENT_LOOKS)}, got {look!r}")
    return GARMENT_LOOKS[look]


def skin_albedo(points, tone, contrast=0.0):
    """(N, 3) skin colour with a faint blotchy variation over the surface (points in metres)."""
    points = np.asarray(points, np.float64)
    variation = 1.0 + 0.5 * contrast * np.sin(60 * points[:, 0]) * np.sin(60 * points[:, 1] + 40 * points[:, 2])
    return np.asarray(tone, np.float64) * variation[:, None]


def background_depth(rays, distance, tilt_deg=15.0):
    """Depth (z) where camera rays (N, 3) with z = 1 meet a plane ``distance`` metres away along the
    optical axis, tilted by ``tilt_deg`` about the camera x axis (a floor or wall behind the scene)."""
    tilt = np.radians(tilt_deg)
    normal = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    with np.errstate(divide='ignore'):
        t = distance * np.cos(tilt) / (rays @ normal)
    return np.where(t > 0, t, np.inf)


def background_albedo(points, contrast=0.0):
    """Floor colour with tiles (0.3 m) and a grain (points in camera coordinates, metres)."""
    points = np.asarray(points, np.float64)
    tiles = ((np.floor(points[:, 0] / 0.3) + np.floor(points[:, 1] / 0.3)) % 2) * 0.06 - 0.03
    grain = 0.5 * contrast * np.sin(150 * points[:, 0] + 3 * np.sin(90 * points[:, 1]))
    return np.asarray(BACKGROUND_RGB, np.float64) * (1.0 + tiles + grain)[:, None]
