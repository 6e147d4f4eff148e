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
    hsv_lower: tuple = (172, 150, 40)     # the sim's red ring; lower H > upper H wraps around 0
    hsv_upper: tuple = (6, 255, 255)      # (not skin: H 6-17, S up to 160)
    extra_hsv_ranges: tuple = ()          # ((lower, upper), ...): more colours of a striped / two-tone garment
    occluder_hsv_ranges: tuple = (((18, 120, 40), (35, 255, 255)),)   # ((lower, upper), ...): grippers
    depth_range_m: tuple = (0.05, 5.0)    # the sensor's range; the gate below narrows it per frame
    gate_reach_ratio: float = 1.5         # garment within this x the gripper distance of the grippers' depths
    gate_min_reach_m: float = 0.15
    gate_spread_mads: float = 5.0         # without grippers: median +- this many MADs of the garment depths
    gate_min_halfwidth_m: float = 0.15
    gate_body_margin_m: float = 0.1       # and no farther than the body's farthest point + this
    closing_px: int = 3
    roi_margin_px: int = 40               # opening search window: garment bounding box + this margin

    @property
    def colour(self):
        """The garment's colour ranges (HsvRange tuple): the main one first."""
        return (HsvRange(tuple(self.hsv_lower), tuple(self.hsv_upper)),) + tuple(
            HsvRange(tuple(lower), tuple(upper)) for lower, upper in self.extra_hsv_ranges)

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
    min_line_pixels: int = 40             # pieces of a thin line with this many pixels: a broken ring
    min_relative_area: float = 0.2        # a second blob this big (vs the largest) makes it ambiguous
    min_hole_area_px: float = 12.0
    ring_fill_ratio: float = 0.5          # no hole and a blob thinner than this: a ring, use all its pixels
    min_visible_hole_fraction: float = 0.75   # hole contour with less of its pixels kept: ring centre line
    depth_window_px: int = 2              # median depth over +-w contour pixels along the contour
    outlier_window: int = 4               # continuity: neighbours either side around the ring (0: off)
    outlier_ratio: float = 5.0            # a point this many median distances from its neighbours' median ...
    outlier_min_m: float = 0.025          # ... and at least this far is dropped
    max_outlier_fraction: float = 0.3     # more dropped: the frame is refused (discontinuous)
    spike_spacing_ratio: float = 2.0      # ordered point this many spacings off its neighbours' midpoint: a spike
    occlusion_margin_m: float = 0.01       # contour pixel next to something this much nearer: dropped
    occlusion_window_px: int = 2          # (0 disables the check)
    voxel_size_m: float = 0.003
    outlier_neighbors: int = 8
    outlier_std_ratio: float = 2.0
    mls_radius_m: float = 0.02
    mls_order: int = 2
    mls_manifold: str = 'curve'
    min_points: int = 12                  # fewer points after filtering -> OpeningNotFound
    max_grasp_gap_m: float = 0.04         # an opening passing farther from a gripper holding it: band tour (0: off)
    tour_voxel_m: float = 0.008           # band tour (band_tour.py): the band's points downsampled to this ...
    tour_radius_m: float = 0.012          # ... and contracted towards its centre line over this radius


@dataclass(frozen=True)
class DepthConfig:
    """How depth is read where it is least to be trusted (contour_depth.py, segmentation.py)."""
    jump_m: float = 0.01                  # depth discontinuity: neighbours differ by more than
    jump_ratio: float = 0.02              # jump_m + jump_ratio * z
    window_radius_px: int = 2             # contour depth from the object's pixels within this window
    tolerance_m: float = 0.015            # depths within this of the window's mode are the object's own


@dataclass(frozen=True)
class BodyConfig:
    depth_range_m: tuple = (0.05, 2.0)
    num_points: int = 1024                # N_b
    depth_extent_m: float = 0.2           # how far the contour is extended along the camera z axis
    closing_px: int = 7                   # fills dropouts and thin things crossing the silhouette
    depth_window_px: int = 3              # contour depth: median over +-w pixels along the contour
    min_area_px: float = 50.0
    include_visible_surface: bool = True   # also keep the seen surface (the top of the head), not only the extended contour
    exclude_margin_px: int = 2            # garment and gripper pixels grown by this are not body (their fringe)
    hidden_bridge_px: int = 31            # garment pixels this wide enclosed by the body are body behind it
    clearance_margin_m: float = 0.005     # the perceived surface's error a planner adds to its clearance
    gate_gap_m: float = 0.1               # body depth gate: the nearest depth cluster (gaps of this between) ...
    gate_margin_m: float = 0.05           # ... +- this
    carve_with_side_cameras: bool = False  # side cameras' frames at capture carve the cloud (body_views.py)
    carve_tolerance_m: float = 0.01       # a camera beside the body drops a point its depth passes this far beyond
    carve_edge_px: int = 2                # a point is judged by the nearest depth this many pixels about its own
    carve_max_conflict: float = 0.02      # a side camera seeing through more of the measured surface is refused


@dataclass(frozen=True)
class PerceptionConfig:
    garment: GarmentConfig = field(default_factory=GarmentConfig)
    opening: OpeningConfig = field(default_factory=OpeningConfig)
    body: BodyConfig = field(default_factory=BodyConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)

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
        if opening.max_grasp_gap_m < 0 or opening.tour_voxel_m <= 0 or opening.tour_radius_m <= 0:
            raise InputError('opening.max_grasp_gap_m must be >= 0, tour_voxel_m and tour_radius_m > 0')
        if opening.mls_radius_m <= 0 or self.body.depth_extent_m < 0:
            raise InputError('opening.mls_radius_m must be > 0 and body.depth_extent_m >= 0')
        body = self.body
        if body.carve_tolerance_m < 0 or body.carve_edge_px < 0 or not 0 <= body.carve_max_conflict <= 1:
            raise InputError('body.carve_tolerance_m and carve_edge_px must be >= 0, carve_max_conflict in [0, 1]')
        garment = self.garment
        ranges = [('garment', (garment.hsv_lower, garment.hsv_upper))]
        ranges += [('garment extra', pair) for pair in garment.extra_hsv_ranges]
        ranges += [('occluder', pair) for pair in garment.occluder_hsv_ranges]
        for what, pair in ranges:
            problem = hsv_range_problem(pair)
            if problem:
                raise InputError(f'{what} colour range: {problem}')

    def with_garment(self, **values):
        """A copy with these garment settings replaced (e.g. learned colour ranges), validated."""
        config = replace(self, garment=replace(self.garment, **{k: _tuples(v) for k, v in values.items()}))
        config.validate()
        return config

    @classmethod
    def from_yaml(cls, path=None, overrides=None):
        with open(path or default_config_path()) as f:
            return cls.from_dict(yaml.safe_load(f), overrides)


def hsv_range_problem(pair):
    """Why (lower, upper) is not an OpenCV HSV range (H 0..179, S and V 0..255, 3 integers each), or None.
    A lower hue above the upper one wraps around 0 (reds); S and V need lower <= upper."""
    try:
        lower, upper = (tuple(int(value) for value in bound) for bound in pair)
    except (TypeError, ValueError):
        return f'expected (lower (h, s, v), upper (h, s, v)), got {pair!r}'
    if len(lower) != 3 or len(upper) != 3:
        return f'expected 3 values (h, s, v) per bound, got {list(lower)} and {list(upper)}'
    for bound in (lower, upper):
        if not (0 <= bound[0] <= 179 and 0 <= bound[1] <= 255 and 0 <= bound[2] <= 255):
            return f'{list(bound)} is outside H 0..179, S and V 0..255'
    if lower[1] > upper[1] or lower[2] > upper[2]:
        return f'lower S, V {list(lower[1:])} above upper {list(upper[1:])}'
    return None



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
