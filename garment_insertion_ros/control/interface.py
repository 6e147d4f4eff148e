"""The controller contract (docs/architecture.md, "Controllers"): observe the opening, the body and the two
gripper positions; answer a bimanual target (2, 3) or a hold (targets None, with the reason in info).

Every controller is one class behind ``Controller``; control/factory.py's ``make_controller(name, task,
config, predictor)`` builds any of them by name so a ROS node can pick one by a parameter.
"""
from dataclasses import dataclass, field

import numpy as np

from garment_insertion_ros.control.frame import AxisFrame

CONTROLLER_NAMES = ('mpc', 'mpc_centroid', 'visual_feedback')


def _points(name, array, rows=None):
    array = np.asarray(array, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or (rows is not None and array.shape[0] != rows):
        expected = f'({rows}, 3)' if rows is not None else '(N, 3)'
        raise ValueError(f'{name} must be {expected}, got {array.shape}')
    return array


class ObservationLost(LookupError):
    """The observer cannot give an observation any more (perception lost the opening for good): the episode
    ends as ``perception_lost`` with this reason."""


@dataclass(frozen=True)
class Observation:
    opening: np.ndarray     # (N_o, 3) ordered opening points
    body: np.ndarray        # (N_b, 3) body points of uniform density
    grippers: np.ndarray    # (2, 3) gripper (end-effector) positions
    extra_clearance: float = 0.0   # cloud units added to the guard's clearance (a moving body: control/motion.py)
    sample_gap: float = 0.0        # cloud units between the body's samples, composed with it (SafetyLimits)

    def __post_init__(self):
        object.__setattr__(self, 'opening', _points('opening', self.opening))
        object.__setattr__(self, 'body', _points('body', self.body))
        object.__setattr__(self, 'grippers', _points('grippers', self.grippers, rows=2))
        for name in ('extra_clearance', 'sample_gap'):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be finite and >= 0, got {getattr(self, name)}')
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Task:
    axis_origin: np.ndarray      # (3,) point on the body axis where depth is 0
    axis_direction: np.ndarray   # (3,) unit vector in the direction of insertion
    target_depth: float          # depth along the axis where the opening should end up
    name: str = ''               # scenario name (selects per-task parameters, e.g. the VF threshold)
    scale: float = 1.0           # cloud units per normalised unit (real opening radius; 1 in the simulator)
    step_budget: int = 0         # decisions allowed per episode (0: not set)
    delta: float = 0.0           # controller step length, normalised (0: the controller config's delta)
    gripper_distance_max: float = 0.0  # guard's largest gripper distance, normalised (0: from the garment)
    # The garment (sim/garments.py): its kind, its opening's rest radius (normalised: 1 when the scale is
    # that radius) and the relative stretch it may take (0: not given; then the guard's fixed gripper
    # distance range applies and the MPC does not check stretch).
    garment_kind: str = ''
    rest_radius: float = 1.0
    permitted_strain: float = 0.0
    grasp_stretch: float = 0.0   # grasped points at most (1 + this) rest diameters apart (0: permitted_strain)

    def __post_init__(self):
        frame = AxisFrame.from_axis(self.axis_origin, self.axis_direction)
        object.__setattr__(self, 'axis_origin', frame.origin)
        object.__setattr__(self, 'axis_direction', frame.direction)
        object.__setattr__(self, 'target_depth', float(self.target_depth))
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f'scale must be positive, got {self.scale}')
        if not (np.isfinite(self.rest_radius) and self.rest_radius > 0):
            raise ValueError(f'rest_radius must be positive, got {self.rest_radius}')
        if not (np.isfinite(self.permitted_strain) and 0 <= self.permitted_strain < 5):
            raise ValueError(f'permitted_strain must be in [0, 5), got {self.permitted_strain}')
        if not (np.isfinite(self.grasp_stretch) and 0 <= self.grasp_stretch < 5):
            raise ValueError(f'grasp_stretch must be in [0, 5), got {self.grasp_stretch}')
        object.__setattr__(self, '_frame', frame)

    @property
    def frame(self):
        return self._frame


@dataclass
class Decision:
    targets: object                     # (2, 3) array, or None to hold (publish no motion)
    info: dict = field(default_factory=dict)   # 'reason' when holding; costs, timings, counts otherwise

    @property
    def hold(self):
        return self.targets is None


def step_length(task, section, guard_section, name):
    """The controller's normalised step: the task's (scene's) delta if set, else the config's; never more
    than the guard's delta_max."""
    delta = float(task.delta) if task.delta else float(section['delta'])
    if delta > float(guard_section['delta_max']):
        raise ValueError(f'{name}: step {delta} exceeds guard.delta_max {guard_section["delta_max"]}')
    return delta


class Controller:
    """Base class: ``reset(seed)`` before an episode, then ``act(obs)`` once per decision."""

    name = 'controller'

    def __init__(self, task, config):
        self.task = task
        self.config = config

    def reset(self, seed=None):
        """Forget episode state; seed any randomness."""

    def act(self, obs):
        raise NotImplementedError
