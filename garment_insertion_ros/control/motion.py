"""A person who moves (the paper assumes a static manikin): what the planner does about the body's motion.

``BodyState`` says where the body is relative to the cloud captured before the task (a rigid displacement,
from perception's body tracking or the simulator) and how fast it moves. From it, before every decision:

- the guard's clearance grows by the fastest body point's speed times ``reaction_time_s``: the body may come
  that much closer before the robot can react to it;
- a body faster than ``max_body_speed``: hold (no new motion) until it has been slower than
  ``resume_speed`` for ``still_time_s``. While the garment is on the body (control/episode.py), holding still
  would let the person drag it: the grippers then follow the body instead (``follow_targets``: they keep
  their place relative to it, each move guard-checked and at most ``retreat_step`` long, up to ``follow_max``
  from where the hold began);
- a body moving away along the task axis faster than ``withdraw_speed`` (a hand pulled back out of a
  sleeve, a head moving away): back the opening out along the axis by ``retreat_step`` (guard-checked like
  any target, never into the body), then hold until the body is still;
- otherwise the controller plans in the body's frame (``to_body_frame``): the axis and the target depth move
  with the body, and the controllers themselves need not know that it moved.

Speeds are in opening radii per second and lengths in opening radii, like the rest of config/control.yaml
(times the task's scale: metres on the robot).
"""
from dataclasses import dataclass, field

import numpy as np


def _rigid(matrix):
    matrix = np.asarray(matrix, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise ValueError(f'a body displacement must be a finite (4, 4) matrix, got shape {matrix.shape}')
    return matrix


def transform_points(matrix, points):
    points = np.asarray(points, dtype=np.float64)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def inverse_rigid(matrix):
    inverse = np.eye(4)
    inverse[:3, :3] = matrix[:3, :3].T
    inverse[:3, 3] = -matrix[:3, :3].T @ matrix[:3, 3]
    return inverse


@dataclass(frozen=True)
class BodyState:
    """The body relative to its captured cloud: points captured at p are now at R p + t (``displacement``),
    moving with ``linear`` velocity at ``centre`` and ``angular`` velocity (rad/s), in cloud units."""
    displacement: np.ndarray = field(default_factory=lambda: np.eye(4))
    linear: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular: np.ndarray = field(default_factory=lambda: np.zeros(3))
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        object.__setattr__(self, 'displacement', _rigid(self.displacement))
        for name in ('linear', 'angular', 'centre'):
            value = np.asarray(getattr(self, name), dtype=np.float64).reshape(3)
            if not np.all(np.isfinite(value)):
                raise ValueError(f'body state {name} is not finite: {value}')
            object.__setattr__(self, name, value)

    @property
    def moved(self):
        return not np.array_equal(self.displacement, np.eye(4))

    @property
    def still(self):
        """Neither displaced from the captured cloud nor moving."""
        return not self.moved and not self.linear.any() and not self.angular.any()

    def point_velocities(self, points):
        return self.linear + np.cross(self.angular, np.asarray(points, dtype=np.float64) - self.centre)

    def max_speed(self, points):
        """The fastest of ``points`` (where the body is now), cloud units per second."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0:
            return float(np.linalg.norm(self.linear))
        return float(np.linalg.norm(self.point_velocities(points), axis=1).max())

    def to_body_frame(self, points):
        """Points where the body is now -> the frame of the captured cloud (where the task is defined)."""
        return transform_points(inverse_rigid(self.displacement), points)

    def from_body_frame(self, points):
        return transform_points(self.displacement, points)


@dataclass(frozen=True)
class MotionLimits:
    max_body_speed: float       # radii/s: faster, and the robot holds
    resume_speed: float         # radii/s: the body counts as still below this ...
    still_time_s: float         # ... for this long, then the robot resumes
    withdraw_speed: float       # radii/s along the task axis, away from the opening: back out
    reaction_time_s: float      # clearance grows by speed x this
    retreat_step: float         # radii: how far one back-out or follow move goes at most
    follow_max: float = 0.0     # radii: how far the grippers follow a moving body during one hold (0: never)
    follow_min_step: float = 0.0   # radii: a smaller follow move is not sent (the tracker's jitter)

    @classmethod
    def from_config(cls, section, scale):
        """From config/control.yaml's ``motion`` section, lengths times ``scale``."""
        limits = cls(max_body_speed=float(section['max_body_speed']) * scale,
                     resume_speed=float(section['resume_speed']) * scale,
                     still_time_s=float(section['still_time_s']),
                     withdraw_speed=float(section['withdraw_speed']) * scale,
                     reaction_time_s=float(section['reaction_time_s']),
                     retreat_step=float(section['retreat_step']) * scale,
                     follow_max=float(section.get('follow_max', 0.0)) * scale,
                     follow_min_step=float(section.get('follow_min_step', 0.0)) * scale)
        if not (0 < limits.resume_speed <= limits.max_body_speed and limits.withdraw_speed > 0
                and limits.still_time_s >= 0 and limits.reaction_time_s >= 0 and limits.retreat_step > 0
                and limits.follow_max >= 0 and limits.follow_min_step >= 0):
            raise ValueError(f'motion limits need 0 < resume_speed <= max_body_speed, withdraw_speed > 0, '
                             f'retreat_step > 0 and non-negative times and follow distances, got {limits}')
        return limits


@dataclass(frozen=True)
class MotionVerdict:
    action: str                 # 'proceed', 'hold' or 'retreat'
    reason: str = ''
    extra_clearance: float = 0.0   # cloud units to add to the guard's clearance for this decision
    speed: float = 0.0          # fastest body point, cloud units/s
    withdraw_rate: float = 0.0  # body speed away from the opening along the task axis, cloud units/s


class MotionRules:
    """Per decision: proceed, hold or retreat, from the body's state (one instance per episode)."""

    def __init__(self, limits, axis_direction):
        self.limits = limits
        self.axis_direction = np.asarray(axis_direction, dtype=np.float64) / np.linalg.norm(axis_direction)
        self._still_since_s = None
        self._unsettled = False     # held or retreated since the body was last still for still_time_s
        self._follow_anchor = None  # (grippers in the body's frame, in the world, nearest body distance)

    def _rates(self, state, body_points):
        """(fastest point's speed, speed along the task axis away from the opening)."""
        axis_now = state.displacement[:3, :3] @ self.axis_direction
        # The insertion goes along +axis: a body moving along +axis (the hand pulled back, the head moving
        # away under the opening) leaves the opening behind, towards the body part's end.
        return state.max_speed(body_points), float(state.linear @ axis_now)

    def moving_fast(self, state, body_points):
        """Whether ``assess`` would hold or back out for this body now (no state is changed)."""
        if state is None:
            return False
        speed, withdraw_rate = self._rates(state, body_points)
        return speed > self.limits.max_body_speed or withdraw_rate > self.limits.withdraw_speed

    def assess(self, state, body_points, now_s):
        if state is None:
            return MotionVerdict('proceed')
        limits = self.limits
        speed, withdraw_rate = self._rates(state, body_points)
        extra = speed * limits.reaction_time_s
        verdict = dict(extra_clearance=extra, speed=speed, withdraw_rate=withdraw_rate)
        if speed < limits.resume_speed:
            if self._still_since_s is None:
                self._still_since_s = now_s
        else:
            self._still_since_s = None
        if withdraw_rate > limits.withdraw_speed:
            self._unsettled = True
            self._follow_anchor = None
            return MotionVerdict('retreat', f'body withdrawing along the axis at {withdraw_rate:.3g}/s '
                                 f'(withdraw_speed {limits.withdraw_speed:.3g}/s): backing the opening out',
                                 **verdict)
        if speed > limits.max_body_speed:
            self._unsettled = True
            return MotionVerdict('hold', f'body moving at {speed:.3g}/s (max_body_speed '
                                 f'{limits.max_body_speed:.3g}/s)', **verdict)
        if self._unsettled:
            still_for = 0.0 if self._still_since_s is None else now_s - self._still_since_s
            if still_for < limits.still_time_s:
                return MotionVerdict('hold', f'waiting for the body to be still for {limits.still_time_s:g} s '
                                     f'(still for {still_for:.2f} s, moving at {speed:.3g}/s)', **verdict)
            self._unsettled = False
        self._follow_anchor = None
        return MotionVerdict('proceed', **verdict)

    def follow_targets(self, state, grippers, body_points):
        """During a hold: (targets, kept distance) that put the grippers back where they were relative to the
        body when the hold began (the same rigid motion as the body's since then), the kept distance being the
        grippers' nearest distance to ``body_points`` then; or None (following is off, no body state, the hold
        has just begun, or the grippers are within ``follow_min_step`` of their place). A move goes at most
        ``retreat_step`` and the grippers at most ``follow_max`` from where the hold began: a person who walks
        away is not followed further."""
        limits = self.limits
        if limits.follow_max <= 0 or state is None:
            return None
        grippers = np.asarray(grippers, dtype=np.float64)
        if self._follow_anchor is None:
            body = np.asarray(body_points, dtype=np.float64).reshape(-1, 3)
            kept = float(np.sqrt(((grippers[:, None] - body[None]) ** 2).sum(-1)).min()) if len(body) else 0.0
            self._follow_anchor = (state.to_body_frame(grippers), grippers.copy(), kept)
            return None
        in_body_frame, start, kept = self._follow_anchor
        place = state.from_body_frame(in_body_frame)
        from_start = np.linalg.norm(place - start, axis=1).max()
        if from_start > limits.follow_max:      # the same fraction for both grippers
            place = start + (place - start) * (limits.follow_max / from_start)
        step = place - grippers
        length = np.linalg.norm(step, axis=1).max()
        if length <= max(limits.follow_min_step, 1e-12):
            return None
        return grippers + step * min(1.0, limits.retreat_step / length), kept

    def retreat_targets(self, state, grippers):
        """Both grippers one retreat step back along the task axis (as the body is oriented now)."""
        axis_now = state.displacement[:3, :3] @ self.axis_direction
        return np.asarray(grippers, dtype=np.float64) - self.limits.retreat_step * axis_now


def rigid_fit(reference, current):
    """(4, 4) least-squares rigid transform taking ``reference`` points onto ``current`` (same order, Kabsch)."""
    reference = np.asarray(reference, dtype=np.float64)
    current = np.asarray(current, dtype=np.float64)
    ref_centre, cur_centre = reference.mean(axis=0), current.mean(axis=0)
    u, _, vt = np.linalg.svd((reference - ref_centre).T @ (current - cur_centre))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = cur_centre - rotation @ ref_centre
    return matrix


def _rotation_vector(rotation):
    angle = np.arccos(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0))
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    return axis / (2.0 * np.sin(angle)) * angle


class BodyStateEstimator:
    """The body's state from stamped body clouds that keep the captured cloud's point order (perception's
    tracked cloud, the simulator's ground truth): each cloud's rigid fit to the first one, and the velocity
    between the oldest and the newest fit within ``window_s``. A cloud with another number of points is a
    new capture and starts again (velocity zero until a second cloud arrives).

    Below the tracker's noise the body counts as not moved: a displacement that shifts the captured cloud's
    centroid less than ``still_shift`` and turns it less than ``still_angle_deg`` is none, and on a body not
    displaced a speed under ``speed_floor`` (cloud units/s; the fastest point) is zero, so a person sitting
    still is planned around as still instead of being held off by the registration's jitter. Such a body is
    planned around as the captured cloud, with the clearance grown by the farthest a point near the grippers
    can move under those two thresholds (``planning_cloud``): a bound, not the jitter seen in the latest cloud,
    so the plan does not change with the frames the tracker happened to see."""

    def __init__(self, window_s=0.3, still_shift=0.0, still_angle_deg=0.0, speed_floor=0.0):
        self.window_s = float(window_s)
        self.still_shift, self.still_angle = float(still_shift), np.deg2rad(float(still_angle_deg))
        self.speed_floor = float(speed_floor)
        self.reset()

    @classmethod
    def from_config(cls, motion, scale=1.0, perceived=True):
        """With the noise floors of the ``motion`` config section (lengths in opening radii, times ``scale``)
        for a perceived body; none for the simulator's body clouds, which have no registration jitter."""
        floors = {name: float(motion.get(name, 0.0)) if perceived else 0.0
                  for name in ('still_shift', 'still_angle_deg', 'speed_floor')}
        return cls(still_shift=floors['still_shift'] * scale, still_angle_deg=floors['still_angle_deg'],
                   speed_floor=floors['speed_floor'] * scale)

    def reset(self):
        self.captured = None
        self.still_bound = 0.0      # the most any captured point moves while the body counts as still
        self._point_bounds = None   # the same per captured point
        self._history = []      # (stamp_s, displacement, centre)
        self.state = None

    def _capture(self, cloud):
        """A new captured cloud, and how far each of its points moves under a rigid motion that shifts its
        centroid less than ``still_shift`` and turns it less than ``still_angle`` (about the centroid:
        |t| + 2 sin(angle / 2) x the point's distance from it)."""
        self.captured, self._history = cloud.copy(), []
        if self.still_shift > 0 or self.still_angle > 0:
            radii = np.linalg.norm(cloud - cloud.mean(axis=0), axis=1)
            self._point_bounds = self.still_shift + 2.0 * np.sin(self.still_angle / 2.0) * radii
        else:
            self._point_bounds = np.zeros(len(cloud))
        self.still_bound = float(self._point_bounds.max(initial=0.0))

    def _fit(self, cloud):
        if np.array_equal(cloud, self.captured):   # a static body: exactly no motion, not a fit's rounding
            return np.eye(4)
        displacement = rigid_fit(self.captured, cloud)
        shift = np.linalg.norm(cloud.mean(axis=0) - self.captured.mean(axis=0))
        angle = np.linalg.norm(_rotation_vector(displacement[:3, :3]))
        return np.eye(4) if shift < self.still_shift and angle < self.still_angle else displacement

    def update(self, cloud, stamp_s):
        cloud = np.asarray(cloud, dtype=np.float64)
        if self.captured is None or len(cloud) != len(self.captured):
            self._capture(cloud)
        if self._history and stamp_s <= self._history[-1][0]:
            return self.state      # the same or an older cloud again: nothing new
        displacement = self._fit(cloud)
        centre = cloud.mean(axis=0)
        self._history = [h for h in self._history if stamp_s - h[0] <= self.window_s] + \
            [(float(stamp_s), displacement, centre)]
        first_stamp, first, first_centre = self._history[0]
        dt = stamp_s - first_stamp
        linear, angular = np.zeros(3), np.zeros(3)
        if dt > 0:
            linear = (centre - first_centre) / dt
            angular = _rotation_vector(displacement[:3, :3] @ first[:3, :3].T) / dt
        moving = BodyState(displacement, linear, angular, centre)
        # The floor hides the tracker's jitter on a body still where it was captured. A body displaced from
        # there has moved: its speed, however slow, is what the clearance's reaction margin is made of.
        if not moving.moved and moving.max_speed(cloud) < self.speed_floor:
            linear, angular = np.zeros(3), np.zeros(3)
        if np.array_equal(displacement, np.eye(4)) and not linear.any() and not angular.any():
            self.state = BodyState(centre=centre)
        else:
            self.state = BodyState(displacement, linear, angular, centre)
        return self.state

    def planning_cloud(self, cloud, grippers=None, reach=np.inf):
        """(cloud to plan around, clearance to add) for the latest ``cloud``. While the body counts as still
        that is the captured cloud, so the tracker's jitter does not change the plan from frame to frame, with
        the most a captured point can move while the body counts as still (or the farthest it lies from its
        place in ``cloud``, if that is farther): clearance kept from the captured cloud plus that distance is
        clearance kept from ``cloud``. Otherwise ``cloud`` itself and 0.

        With ``grippers`` (K, 3) only the points within ``reach`` + ``still_bound`` of one count; ``reach`` is
        how near a gripper's move can bring it to a point it must keep its clearance from (the longest move
        plus the clearance before this addition): a point farther away cannot come within the clearance, and
        on a body that turns the points far from the grippers move the most (a head's extruded neck)."""
        cloud = np.asarray(cloud, dtype=np.float64)
        if self.state is None or not self.state.still or self.captured is None or cloud.shape != self.captured.shape:
            return cloud, 0.0
        moved = np.linalg.norm(cloud - self.captured, axis=1)
        bounds = np.maximum(self._point_bounds, moved)
        grippers = None if grippers is None else np.asarray(grippers, dtype=np.float64).reshape(-1, 3)
        if grippers is not None and len(grippers) and np.all(np.isfinite(grippers)):   # else every point
            gaps = np.linalg.norm(self.captured[:, None, :] - grippers[None, :, :], axis=2).min(axis=1)
            bounds = bounds[gaps <= float(reach) + max(self.still_bound, float(moved.max(initial=0.0)))]
        return self.captured, float(bounds.max(initial=0.0))
