"""Scripted rigid motion of the body over time: a person who nods, turns, drifts, steps back or pulls a
hand out while being dressed. Plain numpy; the simulator (sim/world.py) moves the PyBullet body along it,
and ``moving_points`` applies a profile to any point cloud (e.g. a test rig without a simulator).

A motion is a displacement ``D(t)`` (4x4, in the units of the points it moves) taking the body's rest
pose to its pose at time ``t`` (seconds since the motion clock started): ``x(t) = D(t) x(0)``.

Profiles (``speed`` in metres per second for translations, radians per second for rotations, at the
scene's real scale; distances in metres, angles in degrees):

- ``static``    no motion (the simulator does not touch the body at all, so results are unchanged).
- ``slow``      a slow sideways drift and back: ``amplitude`` sin(speed t / amplitude) along ``direction``
                (default: the horizontal perpendicular of the task axis); peak speed = ``speed``.
- ``nod``       a nod, ``amplitude`` degrees each way about ``axis`` (default the same lateral direction)
                through ``pivot`` (default the task axis at the target depth: the ears, the wrist); peak
                rate = ``speed``.
- ``turn``      a turn by ``amplitude`` degrees about the task axis, eased in and out (peak rate =
                ``speed``), then held.
- ``step_back`` a translation by ``amplitude`` metres along ``direction`` (default +x of the scene: away
                from the robot, which every scene faces along base +x), eased (peak speed = ``speed``), held.
- ``withdraw``  the same along the task axis (a hand pulled back, away from the opening), then held.
- ``random``    smooth random translation and rotation (sums of sinusoids, seeded), scaled so that no
                point within ``radius`` metres of the pivot moves faster than ``speed`` and the
                translation stays within ``amplitude`` metres (rotation within ``angle_deg``).

Every profile starts at ``start_s`` (the one-shot profiles by default a little into the episode, so the
insertion is under way when the person moves).
"""
import dataclasses

import numpy as np

PROFILES = ('static', 'slow', 'nod', 'turn', 'step_back', 'withdraw', 'random')

# Per profile: speed (m/s or rad/s), amplitude (m or deg), start_s. Chosen as what a person sitting to be
# dressed plausibly does: a sway of a few cm over ~20 s, a nod of 15 deg, a 30 deg head turn, a 10 cm step
# back, a hand pulled back 15 cm.
DEFAULTS = {
    'static': (0.0, 0.0, 0.0),
    'slow': (0.01, 0.03, 0.0),
    'nod': (0.3, 15.0, 0.0),
    'turn': (0.5, 30.0, 1.0),
    'step_back': (0.05, 0.10, 3.0),
    'withdraw': (0.10, 0.15, 3.0),
    'random': (0.03, 0.05, 0.0),
}
ROTATIONS = ('nod', 'turn')


@dataclasses.dataclass(frozen=True)
class MotionSpec:
    """A motion profile and its parameters (None: the profile's default). The scene YAML's ``motion:``
    section holds these keys; ``InsertionEnv(scene, motion=...)`` and ``set_motion`` override it."""
    profile: str = 'static'
    speed: float = None          # m/s (slow, step_back, withdraw, random) or rad/s (nod, turn)
    amplitude: float = None      # m (slow, step_back, withdraw, random) or deg (nod, turn)
    start_s: float = None        # the motion starts this long after the clock started
    direction: tuple = None      # translation direction (slow, step_back), scene axes
    axis: tuple = None           # rotation axis (nod), scene axes
    pivot: tuple = None          # rotation centre, normalised scene coordinates (nod, turn, random)
    radius: float = 0.15         # random: m from the pivot within which no point exceeds ``speed``
    angle_deg: float = 10.0      # random: largest rotation
    seed: int = None             # random: None = the episode's seed

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise ValueError(f'unknown body motion profile {self.profile!r}: one of {", ".join(PROFILES)}')
        for name in ('speed', 'amplitude', 'start_s', 'radius', 'angle_deg'):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise ValueError(f'body motion {name} must be a finite number >= 0, got {value!r}')
        for name in ('direction', 'axis', 'pivot'):
            value = getattr(self, name)
            if value is not None:
                vector = np.asarray(value, float)
                if vector.shape != (3,) or not np.all(np.isfinite(vector)):
                    raise ValueError(f'body motion {name} must be 3 finite numbers, got {value!r}')
                if name != 'pivot' and np.linalg.norm(vector) < 1e-9:
                    raise ValueError(f'body motion {name} must not be zero')

    @classmethod
    def from_dict(cls, values):
        """From a scene's ``motion:`` section (or a plain profile name)."""
        if values is None:
            return cls()
        if isinstance(values, str):
            return cls(profile=values)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f'scene section \'motion\': unknown keys {sorted(unknown)}')
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})

    def with_overrides(self, profile=None, speed=None, **params):
        """This spec with another profile (its own defaults, not this one's) and/or parameters."""
        if profile is not None and profile != self.profile:
            return MotionSpec(profile=profile, speed=speed, **params)
        return dataclasses.replace(self, **({'speed': speed} if speed is not None else {}), **params)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def lateral_direction(axis_direction):
    """The horizontal direction perpendicular to the task axis (y for a vertical axis)."""
    lateral = np.cross(_unit(axis_direction), (0.0, 0.0, 1.0))
    return _unit(lateral) if np.linalg.norm(lateral) > 1e-6 else np.array([0.0, 1.0, 0.0])


def rotation_matrix(rotation_vector):
    """Rodrigues: (3,) axis * angle -> (3, 3)."""
    r = np.asarray(rotation_vector, float)
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return np.eye(3)
    k = r / angle
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def rotation_vector(matrix):
    """(3, 3) rotation -> (3,) axis * angle (angle in [0, pi])."""
    m = np.asarray(matrix, float)
    cos = np.clip((np.trace(m) - 1) / 2, -1.0, 1.0)
    angle = float(np.arccos(cos))
    if angle < 1e-9:
        return 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    if angle > np.pi - 1e-6:
        # Near a half turn the antisymmetric part vanishes: the axis is the dominant column of (m + I).
        column = np.argmax(np.diag(m))
        axis = _unit(m[:, column] + np.eye(3)[column])
        return angle * axis
    axis = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) / (2 * np.sin(angle))
    return angle * axis


def rigid(rotation, centre, translation):
    """4x4 of ``x -> centre + rotation (x - centre) + translation``."""
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = np.asarray(centre, float) - rotation @ np.asarray(centre, float) + np.asarray(translation, float)
    return matrix


def transform(matrix, points):
    points = np.asarray(points, float)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def twist_between(before, after, dt, point):
    """(linear velocity of ``point`` (its position under ``before``), angular velocity) of the motion
    from displacement ``before`` to ``after`` in ``dt`` seconds (finite difference, world frame)."""
    delta = after @ np.linalg.inv(before)
    angular = rotation_vector(delta[:3, :3]) / dt
    start = transform(before, point)
    linear = (transform(delta, start) - start) / dt
    return linear, angular


def _ease(elapsed, total):
    """Fraction 0..1 of a cosine ease-in-out lasting ``total`` seconds (peak rate pi / (2 total))."""
    if total <= 0:
        return 1.0 if elapsed > 0 else 0.0
    u = min(max(elapsed / total, 0.0), 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * u))


class BodyMotion:
    """A MotionSpec made concrete for one body: ``displacement(t)`` (4x4), ``apply(points, t)`` and
    ``velocity(t, point)``.

    ``scale`` is metres per unit of the points the motion moves (a scene's ``scale`` for normalised
    simulator points, 1 for clouds in metres). The task axis (``axis_origin``, ``axis_direction``,
    ``target_depth``, in those units) gives the default directions and pivot. ``seed`` draws the
    ``random`` profile when the spec has none."""

    def __init__(self, spec=None, scale=1.0, axis_origin=(0.0, 0.0, 0.0), axis_direction=(0.0, 0.0, -1.0),
                 target_depth=0.0, seed=0):
        spec = spec if isinstance(spec, MotionSpec) else MotionSpec.from_dict(spec)
        self.spec = spec
        self.scale = float(scale)
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f'body motion scale must be positive metres per unit, got {scale!r}')
        speed, amplitude, start = DEFAULTS[spec.profile]
        self.speed = float(speed if spec.speed is None else spec.speed)
        self.amplitude = float(amplitude if spec.amplitude is None else spec.amplitude)
        self.start_s = float(start if spec.start_s is None else spec.start_s)
        axis_direction = _unit(axis_direction)
        self.axis_direction = axis_direction
        self.axis_origin = np.asarray(axis_origin, float)
        lateral = lateral_direction(axis_direction)
        self.pivot = (self.axis_origin + float(target_depth) * axis_direction if spec.pivot is None
                      else np.asarray(spec.pivot, float))
        profile = spec.profile
        if profile == 'slow':
            self.direction = _unit(spec.direction) if spec.direction is not None else lateral
        elif profile == 'step_back':
            self.direction = _unit(spec.direction) if spec.direction is not None else np.array([1.0, 0.0, 0.0])
        elif profile == 'withdraw':
            self.direction = axis_direction
        else:
            self.direction = None
        if profile == 'nod':
            self.axis = _unit(spec.axis) if spec.axis is not None else lateral
        elif profile == 'turn':
            self.axis = _unit(spec.axis) if spec.axis is not None else axis_direction
            if spec.pivot is None:
                self.pivot = self.axis_origin     # about the task axis itself
        else:
            self.axis = None
        self._random = self._draw_random(spec.seed if spec.seed is not None else seed) if profile == 'random' else None

    @property
    def is_static(self):
        """True when nothing ever moves (``static``, or a zero speed or amplitude)."""
        return self.spec.profile == 'static' or self.speed == 0.0 or self.amplitude == 0.0

    # ---- the profiles ---------------------------------------------------------------------------------
    def _rotation_and_translation(self, elapsed):
        """(rotation vector about the pivot, translation) in the points' units, ``elapsed`` >= 0 seconds."""
        profile, speed = self.spec.profile, self.speed
        zero = np.zeros(3)
        if profile == 'slow':
            amplitude = self.amplitude / self.scale
            return zero, self.direction * amplitude * np.sin(speed / self.amplitude * elapsed)
        if profile == 'nod':
            angle = np.deg2rad(self.amplitude)
            return self.axis * angle * np.sin(speed / angle * elapsed), zero
        if profile == 'turn':
            angle = np.deg2rad(self.amplitude)
            return self.axis * angle * _ease(elapsed, np.pi * angle / (2 * speed)), zero
        if profile in ('step_back', 'withdraw'):
            distance = self.amplitude
            return zero, self.direction * (distance / self.scale) * _ease(elapsed, np.pi * distance / (2 * speed))
        if profile == 'random':
            return self._random_pose(elapsed)
        return zero, zero

    def _draw_random(self, seed):
        """Per component (3 translation, 3 rotation): 3 sinusoids with frequencies 0.05-0.3 Hz, scaled so
        that the bounds in the class docstring hold (sum of |a w| per component bounds its rate)."""
        rng = np.random.default_rng([int(seed), 0x6d6f7665])
        omega = 2 * np.pi * rng.uniform(0.05, 0.3, (2, 3, 3))
        phase = rng.uniform(0, 2 * np.pi, (2, 3, 3))
        weight = rng.uniform(0.5, 1.0, (2, 3, 3))
        radius = max(self.spec.radius, 1e-6)
        angle = np.deg2rad(self.spec.angle_deg)
        # Half the speed budget to translation, half to rotation (times the radius).
        rate_bound = np.linalg.norm(np.abs(weight * omega).sum(axis=2), axis=1)      # (2,): per unit weight
        size_bound = np.linalg.norm(weight.sum(axis=2), axis=1)
        translation_gain = min(0.5 * self.speed / rate_bound[0], self.amplitude / size_bound[0])
        rotation_gain = min(0.5 * self.speed / radius / rate_bound[1], angle / size_bound[1])
        gains = np.array([translation_gain, rotation_gain])[:, None, None]
        return weight * gains, omega, phase

    def _random_pose(self, elapsed):
        weight, omega, phase = self._random
        # sin(w t + phase) - sin(phase): starts at the rest pose
        values = (weight * (np.sin(omega * elapsed + phase) - np.sin(phase))).sum(axis=2)
        return values[1], values[0] / self.scale

    # ---- public -------------------------------------------------------------------------------------
    def displacement(self, t):
        """4x4 taking rest-pose points to their pose at time ``t`` (seconds)."""
        if self.is_static:
            return np.eye(4)
        rotation, translation = self._rotation_and_translation(max(0.0, float(t) - self.start_s))
        return rigid(rotation_matrix(rotation), self.pivot, translation)

    def apply(self, points, t):
        """Rest-pose points (N, 3) moved to time ``t``."""
        return transform(self.displacement(t), points)

    def velocity(self, t, point, dt=1e-3):
        """(linear (3,), angular (3,)) at time ``t``: the velocity of the material point whose rest position
        is ``point`` (units per second) and the angular velocity (rad/s), by a central difference."""
        if self.is_static:
            return np.zeros(3), np.zeros(3)
        before, after = self.displacement(t - dt / 2), self.displacement(t + dt / 2)
        return twist_between(before, after, dt, point)

    def point_velocities(self, points, t, dt=1e-3):
        """(N, 3) velocities of rest-pose points at time ``t`` (units per second)."""
        linear, angular = self.velocity(t, np.zeros(3), dt)
        moved = self.apply(points, t)
        origin = transform(self.displacement(t), np.zeros(3))
        return linear + np.cross(angular, moved - origin)


def motion_for_scene(spec, scene, seed=0):
    """The BodyMotion of ``spec`` (a MotionSpec, dict or profile name) for a Scene (normalised units)."""
    task = scene.task
    return BodyMotion(spec, scene.scale, task.axis_origin, task.axis_direction, task.target_depth, seed)


def moving_points(points, profile='static', speed=None, times=0.0, scale=1.0, axis_origin=(0.0, 0.0, 0.0),
                  axis_direction=(0.0, 0.0, -1.0), target_depth=0.0, seed=0, **params):
    """Any cloud moved along a profile: (N, 3) rest points -> (N, 3) at a scalar time or (T, N, 3) for an
    array of times (seconds). ``scale``: metres per unit of ``points`` (1 for metres); other keyword
    arguments as in MotionSpec (amplitude, start_s, direction, axis, pivot, radius, angle_deg)."""
    motion = BodyMotion(MotionSpec(profile=profile, speed=speed, **params), scale, axis_origin, axis_direction,
                        target_depth, seed)
    times_array = np.asarray(times, float)
    if times_array.ndim == 0:
        return motion.apply(points, float(times_array))
    return np.stack([motion.apply(points, float(t)) for t in times_array])


__all__ = ['PROFILES', 'DEFAULTS', 'MotionSpec', 'BodyMotion', 'motion_for_scene', 'moving_points',
           'rotation_matrix', 'rotation_vector', 'twist_between', 'rigid', 'transform']
