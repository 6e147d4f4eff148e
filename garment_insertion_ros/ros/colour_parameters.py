"""The perception_node's garment colour parameters <-> the perception config's garment section.

Each bound of the main HSV range is one integer parameter (``garment_hue_min`` ... ``garment_value_max``), so
a user sets a garment's colour on the command line; the extra and occluder ranges are flat lists of 6
integers per range. The ranges are checked here, with the parameter's name in the error.
"""
from garment_insertion_ros.perception.config import GarmentConfig, hsv_range_problem
from garment_insertion_ros.ros.params import ParamSpec


def _colour_parameters():
    garment, defaults = GarmentConfig(), []
    for bound, values in (('min', garment.hsv_lower), ('max', garment.hsv_upper)):
        for channel, top, value in zip(('hue', 'saturation', 'value'), (179, 255, 255), values):
            defaults.append(ParamSpec(
                f'garment_{channel}_{bound}', int(value), f'garment colour range: {bound}imum OpenCV {channel} '
                f'(0..{top})' + ('; hue_min > hue_max wraps around 0 (reds)' if channel == 'hue' else ''),
                min=0, max=top))
    return tuple(defaults) + (
        ParamSpec('garment_extra_hsv_ranges', [], 'more garment colours (a striped or two-tone garment): 6 integers '
                  'per range, h_min s_min v_min h_max s_max v_max', list_type='integer'),
        ParamSpec('occluder_hsv_ranges', [int(v) for lower, upper in garment.occluder_hsv_ranges for v in (*lower, *upper)],
                  "colours of what holds the garment (the grippers): 6 integers per range as above; their pixels "
                  "bridge the garment's outline but give no depth"),
    )


COLOUR_PARAMETERS = _colour_parameters()
_RANGE_LISTS = ('garment_extra_hsv_ranges', 'occluder_hsv_ranges')
COLOUR_PARAMETER_NAMES = {spec.name for spec in COLOUR_PARAMETERS}


def colour_overrides(params):
    """The garment section overrides (PerceptionConfig) for the node's colour parameters; ValueError naming
    the parameter for a bad range list."""
    lower = [int(params[f'garment_{channel}_min']) for channel in ('hue', 'saturation', 'value')]
    upper = [int(params[f'garment_{channel}_max']) for channel in ('hue', 'saturation', 'value')]
    lists = {}
    for name in _RANGE_LISTS:
        values = [int(v) for v in params[name]]
        if len(values) % 6:
            raise ValueError(f"'{name}' needs 6 integers per range (h s v min, h s v max), got {len(values)} values")
        lists[name] = [[values[i:i + 3], values[i + 3:i + 6]] for i in range(0, len(values), 6)]
        for pair in lists[name]:
            problem = hsv_range_problem(pair)
            if problem:
                raise ValueError(f"'{name}': {problem}")
    problem = hsv_range_problem((lower, upper))
    if problem:
        raise ValueError(f'garment colour range: {problem}')
    return {'hsv_lower': lower, 'hsv_upper': upper, 'extra_hsv_ranges': lists['garment_extra_hsv_ranges'],
            'occluder_hsv_ranges': lists['occluder_hsv_ranges']}


def colour_parameter_values(garment):
    """The node's colour parameter values of a GarmentConfig (e.g. learned by calibration)."""
    values = {}
    for bound, hsv in (('min', garment.hsv_lower), ('max', garment.hsv_upper)):
        for channel, value in zip(('hue', 'saturation', 'value'), hsv):
            values[f'garment_{channel}_{bound}'] = int(value)
    values['garment_extra_hsv_ranges'] = [int(v) for lower, upper in garment.extra_hsv_ranges
                                          for v in (*lower, *upper)]
    return values
