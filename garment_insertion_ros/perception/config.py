"""Algorithm parameters of the perception core, loaded from ``config/perception.yaml``.

These are not a node's ``ros__parameters``: the perception node reads its own parameters and may pass
overrides (``PerceptionConfig.from_dict(..., overrides)``).
"""
from dataclasses import dataclass, field, fields, replace

import yaml

from garment_insertion_ros.ros.paths import config_file

from .errors import InputError
from .segmentation import HsvRange

CONFIG_NAME = 'perception.yaml'


def default_config_path():
    """config/perception.yaml, found by the package's one shipped-file lookup (ros/paths.py)."""
    return str(config_file(CONFIG_NAME))


@dataclass(frozen=True)
class GarmentConfig:
    hsv_lower: tuple = (170, 120, 40)     # the sim's red ring; lower H > upper H wraps around 0
    hsv_upper: tuple = (10, 255, 255)
    occluder_hsv_ranges: tuple = (((18, 120, 40), (35, 255, 255)),)   # ((lower, upper), ...): grippers
    depth_range_m: tuple = (0.05, 5.0)
    closing_px: int = 3
    roi_margin_px: int = 40               # opening search window: garment bounding box + this margin

    @property
    def colour(self):
        return HsvRange(tuple(self.hsv_lower), tuple(self.hsv_upper))

    @property
    def occluders(self):
        return tuple(HsvRange(tuple(lower), tuple(upper)) for lower, upper in self.occluder_hsv_ranges)


@dataclass(frozen=True)
class OpeningConfig:
    num_points: int = 32                  # N_o
    contour: str = 'midline'              # 'midline' (middle of the band) or 'inner' (hole, the paper)
    bridge_gaps_px: tuple = (7, 15, 25)   # closings tried in turn until the garment is one blob
    bridge_line_gaps_px: tuple = (3, 5, 7, 9, 11, 15, 21)   # then dilations, until one blob with a hole
    min_contour_area_px: float = 30.0     # smaller blobs are noise
    min_relative_area: float = 0.2        # a second blob this big (vs the largest) makes it ambiguous
    min_hole_area_px: float = 12.0
    ring_fill_ratio: float = 0.5          # no hole and a blob thinner than this: a ring, use all its pixels
    min_visible_hole_fraction: float = 0.75   # hole contour with less of its pixels kept: ring centre line
    depth_window_px: int = 2              # median depth over +-w contour pixels along the contour
    occlusion_margin_m: float = 0.01       # contour pixel next to something this much nearer: dropped
    occlusion_window_px: int = 2          # (0 disables the check)
    voxel_size_m: float = 0.003
    outlier_neighbors: int = 8
    outlier_std_ratio: float = 2.0
    mls_radius_m: float = 0.02
    mls_order: int = 2
    mls_manifold: str = 'curve'
    min_points: int = 12                  # fewer points after filtering -> OpeningNotFound


@dataclass(frozen=True)
class BodyConfig:
    depth_range_m: tuple = (0.05, 2.0)
    num_points: int = 256                 # N_b
    depth_extent_m: float = 0.2           # how far the contour is extended along the camera z axis
    closing_px: int = 7                   # fills dropouts and thin things crossing the silhouette
    depth_window_px: int = 3              # contour depth: median over +-w pixels along the contour
    min_area_px: float = 50.0
    include_visible_surface: bool = False  # also keep the seen top surface, not only the extended contour


@dataclass(frozen=True)
class PerceptionConfig:
    garment: GarmentConfig = field(default_factory=GarmentConfig)
    opening: OpeningConfig = field(default_factory=OpeningConfig)
    body: BodyConfig = field(default_factory=BodyConfig)

    @classmethod
    def from_dict(cls, data, overrides=None):
        """Build from a nested dict {garment: {...}, opening: {...}, body: {...}}; unknown keys raise."""
        data = _merge(data or {}, overrides or {})
        sections = {}
        for section in fields(cls):
            section_type = section.default_factory
            values = dict(data.get(section.name) or {})
            known = {f.name for f in fields(section_type)}
            unknown = set(values) - known
            if unknown:
                raise InputError(f'unknown perception parameters in {section.name}: {sorted(unknown)}')
            values = {name: _tuples(value) for name, value in values.items()}
            sections[section.name] = replace(section_type(), **values)
        unknown_sections = set(data) - {f.name for f in fields(cls)}
        if unknown_sections:
            raise InputError(f'unknown perception sections: {sorted(unknown_sections)}')
        config = cls(**sections)
        config.validate()
        return config

    def validate(self):
        opening = self.opening
        if opening.contour not in ('inner', 'midline'):
            raise InputError(f"opening.contour must be 'inner' or 'midline', got {opening.contour!r}")
        if opening.mls_manifold not in ('surface', 'curve') or opening.mls_order not in (1, 2):
            raise InputError(f'opening.mls_manifold must be surface/curve and mls_order 1/2, got '
                             f'{opening.mls_manifold!r}/{opening.mls_order}')
        if opening.num_points < 3 or self.body.num_points < 1:
            raise InputError('opening.num_points must be >= 3 and body.num_points >= 1')
        if opening.mls_radius_m <= 0 or self.body.depth_extent_m < 0:
            raise InputError('opening.mls_radius_m must be > 0 and body.depth_extent_m >= 0')

    @classmethod
    def from_yaml(cls, path=None, overrides=None):
        with open(path or default_config_path()) as f:
            return cls.from_dict(yaml.safe_load(f), overrides)


def _tuples(value):
    """YAML lists -> (nested) tuples, so configs stay hashable and immutable."""
    return tuple(_tuples(item) for item in value) if isinstance(value, (list, tuple)) else value


def _merge(base, overrides):
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged
