"""Automatic depth gate of the garment: the depths where the garment can be in this frame, so that
garment-coloured pixels carrying the depth of the floor behind (mixed pixels on the band's edge) or of
another thing of the same colour farther away are not taken for the garment. No per-scene range:

* with the grippers' positions (the robot knows them; camera frame): the garment hangs from them, so
  it lies within ``gate_reach_ratio`` x their distance (at least ``gate_min_reach_m``) of their depths;
* without: around the garment-coloured pixels' own depths, median +- max(``gate_min_halfwidth_m``,
  ``gate_spread_mads`` x their scaled median absolute deviation);
* with a captured body (camera frame), no farther than the body's farthest point plus
  ``gate_body_margin_m`` (the garment goes onto the body, not behind it);
* always within the sensor's ``depth_range_m``.
"""
import numpy as np

from .inputs import valid_depth_mask

MAD_TO_STD = 1.4826


def garment_depth_gate(depth, colour, config, grippers=None, body=None):
    """(near, far) metres for the garment mask. ``colour``: the garment-coloured pixels."""
    near, far = config.depth_range_m
    if grippers is not None and len(grippers):
        grippers = np.asarray(grippers, np.float64)
        separation = float(np.linalg.norm(grippers.max(axis=0) - grippers.min(axis=0)))
        reach = max(config.gate_reach_ratio * separation, config.gate_min_reach_m)
        low, high = grippers[:, 2].min() - reach, grippers[:, 2].max() + reach
    else:
        values = depth[colour & valid_depth_mask(depth)]
        if not len(values):
            return float(near), float(far)
        centre = float(np.median(values))
        spread = max(config.gate_min_halfwidth_m, config.gate_spread_mads * MAD_TO_STD *
                     float(np.median(np.abs(values - centre))))
        low, high = centre - spread, centre + spread
    if body is not None and len(body):
        high = min(high, float(np.max(np.asarray(body)[:, 2])) + config.gate_body_margin_m)
    return float(max(near, low)), float(max(min(far, high), max(near, low)))
