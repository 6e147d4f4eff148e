"""What an RGB-D camera of the RealSense class makes of a scene: a supersampled rendering (colour, depth
and labels at ``k`` times the resolution in each direction) reduced to the sensor's pixels with the
artefacts a real camera shows, at three levels (``clean``, ``realistic``, ``harsh``).

Per sensor pixel (one block of k x k sub-samples):

* colour: the mean of the block (anti-aliased edges: a pixel half on the band and half on the floor has
  a mixed colour), then per-pixel noise;
* depth: the centre sub-sample's depth; on a depth discontinuity (the block's sub-samples span more than
  ``jump_m(z)``) a share ``flying_fraction`` of the pixels returns the mean depth of the block's returns
  instead (mixed or "flying" pixels, which lie anywhere between the front surface and the background)
  and a share ``edge_dropout`` returns nothing;
* noise that grows with the square of the depth (stereo), random dropout, blob-shaped holes, a
  colour/depth misregistration of ``depth_shift_px`` and quantisation to the 16UC1 millimetre.

Labels (the ground truth of what each pixel shows) are the centre sub-sample's. The scene renderers
(``synthetic.render`` for analytic shapes, ``sim_frames.render_realistic`` for the simulator's scenes)
add the scene content a real room has: shading and fabric texture, skin-toned bodies, a background.
"""
from dataclasses import dataclass, replace

import cv2
import numpy as np


@dataclass(frozen=True)
class ArtefactLevel:
    name: str
    supersample: int = 3            # sub-samples per sensor pixel and direction (anti-aliasing)
    flying_fraction: float = 0.0    # discontinuity pixels returning the block's mean depth
    edge_dropout: float = 0.0       # discontinuity pixels returning nothing
    depth_noise_at_1m: float = 0.0  # depth noise std (m) at 1 m; it scales with z^2
    dropout: float = 0.0            # random pixels without a return
    hole_fraction: float = 0.0      # share of the image covered by blob-shaped holes
    colour_noise: float = 0.0       # per-pixel colour noise std (8-bit levels)
    texture_contrast: float = 0.0   # amplitude of the fabric weave / skin texture (scene renderers)
    depth_shift_px: int = 0         # colour/depth misregistration (columns)
    quantum_m: float = 0.0          # depth quantisation (16UC1: 1 mm)
    background_m: float = 2.0       # distance of the floor / wall behind the scene (0: none)

    def jump_m(self, z):
        """Depth span of a block above which it is a depth discontinuity."""
        return 0.01 + 0.02 * z


LEVELS = {
    'clean': ArtefactLevel('clean'),
    'realistic': ArtefactLevel('realistic', flying_fraction=0.5, edge_dropout=0.2, depth_noise_at_1m=0.004,
                               dropout=0.01, colour_noise=3.0, texture_contrast=0.08, quantum_m=0.001),
    'harsh': ArtefactLevel('harsh', flying_fraction=0.9, edge_dropout=0.3, depth_noise_at_1m=0.008,
                           dropout=0.03, hole_fraction=0.02, colour_noise=6.0, texture_contrast=0.15,
                           depth_shift_px=1, quantum_m=0.001),
}
LEVEL_NAMES = tuple(LEVELS)


def artefact_level(level):
    """An ArtefactLevel from a name in LEVELS (or an ArtefactLevel, returned as it is)."""
    if isinstance(level, ArtefactLevel):
        return level
    if level not in LEVELS:
        raise ValueError(f"artefact level must be one of {', '.join(LEVELS)}, got {level!r}")
    return LEVELS[level]


def subpixel_offsets(k):
    """Offsets (pixels) of the k sub-sample centres of a pixel along one direction."""
    return (np.arange(k) + 0.5) / k - 0.5


def blocks(image, k):
    """(kH, kW, ...) -> (H, W, k*k, ...) sub-sample blocks, row-major within a block."""
    height, width = image.shape[0] // k, image.shape[1] // k
    rest = image.shape[2:]
    shaped = image[:height * k, :width * k].reshape(height, k, width, k, *rest)
    return np.moveaxis(shaped, 2, 1).reshape(height, width, k * k, *rest)


@dataclass
class SensorImages:
    rgb: np.ndarray           # (H, W, 3) uint8
    depth: np.ndarray         # (H, W) float32 metres, 0 = no return
    labels: np.ndarray        # (H, W) what the pixel centre shows (renderer's labels)
    flying: np.ndarray        # (H, W) bool: pixels that returned a mixed depth


def capture(colour_hi, depth_hi, labels_hi, level, rng):
    """Supersampled colour (kH, kW, 3) float 0-255, depth (kH, kW) metres (0 / inf / NaN: nothing hit)
    and labels (kH, kW) -> the sensor's SensorImages at (H, W) with ``level``'s artefacts."""
    level = artefact_level(level)
    k = level.supersample
    colour = blocks(np.asarray(colour_hi, np.float64), k).mean(axis=2)
    sub = blocks(np.asarray(depth_hi, np.float64), k)
    with np.errstate(invalid='ignore'):
        hit = np.isfinite(sub) & (sub > 0)
    centre_index = (k // 2) * k + k // 2
    depth = np.where(hit[..., centre_index], sub[..., centre_index], 0.0)
    labels = blocks(np.asarray(labels_hi), k)[..., centre_index]
    count = hit.sum(axis=2)
    near = np.where(hit, sub, np.inf).min(axis=2)
    far = np.where(hit, sub, -np.inf).max(axis=2)
    mean = np.where(hit, sub, 0.0).sum(axis=2) / np.maximum(count, 1)
    with np.errstate(invalid='ignore'):
        edge = (count > 0) & ((count < k * k) | (far - near > level.jump_m(np.where(count > 0, near, 0.0))))
    draw = rng.random(depth.shape)
    flying = edge & (draw < level.flying_fraction)
    depth = np.where(flying, mean, depth)
    depth[edge & (draw >= level.flying_fraction) & (draw < level.flying_fraction + level.edge_dropout)] = 0.0
    seen = depth > 0
    if level.depth_noise_at_1m > 0:
        depth[seen] += rng.normal(0.0, 1.0, seen.sum()) * level.depth_noise_at_1m * depth[seen] ** 2
    if level.dropout > 0:
        depth[rng.random(depth.shape) < level.dropout] = 0.0
    if level.hole_fraction > 0:
        depth[_holes(depth.shape, level.hole_fraction, rng)] = 0.0
    if level.depth_shift_px:
        depth = np.roll(depth, level.depth_shift_px, axis=1)
        flying = np.roll(flying, level.depth_shift_px, axis=1)
        depth[:, :level.depth_shift_px] = 0.0
    if level.quantum_m > 0:
        depth = np.round(depth / level.quantum_m) * level.quantum_m
    if level.colour_noise > 0:
        colour = colour + rng.normal(0.0, level.colour_noise, colour.shape)
    rgb = np.clip(np.round(colour), 0, 255).astype(np.uint8)
    return SensorImages(rgb, np.maximum(depth, 0.0).astype(np.float32), labels, flying)


def _holes(shape, fraction, rng):
    """Blob-shaped regions without depth (specular or dark patches) covering about ``fraction``."""
    height, width = shape
    mask = np.zeros(shape, np.uint8)
    radius_range = (2, max(3, min(height, width) // 40))
    covered, target = 0, fraction * height * width
    while covered < target:
        radius = int(rng.integers(*radius_range))
        centre = (int(rng.integers(width)), int(rng.integers(height)))
        cv2.circle(mask, centre, radius, 1, -1)
        covered += np.pi * radius ** 2
    return mask > 0


def with_supersample(level, k):
    return replace(artefact_level(level), supersample=int(k))
