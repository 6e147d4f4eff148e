"""Body families: procedural, seeded bodies at human sizes, each dressed with the garments it would wear.

A family draws one body per seed (sizes in metres, then normalised by the garment's rest radius, the
scene's ``scale``) and builds the whole scene around it: the garment's cloth and permitted strain
(sim/garments.py), the gripper start before the body's tip, the task axis along the limb or the head and
the target depth (the ears, the wrist, the middle of the forearm or of the calf).

- ``head``: skull size and aspect, ears or none, a hair bun or a ponytail or neither, tilt and turn;
  dressed from above with a gown's neck opening or a circular scarf.
- ``hand``: an open hand (thumb angle and spread) or a fist, turned and tilted about the forearm; a
  sleeve or a jacket's armhole from the fingertips to the wrist.
- ``forearm``: the hand (open or a fist) on a tapering forearm, the elbow bent; a sleeve or a stiff
  armhole from the fingertips to the middle of the forearm.
- ``leg``: an extended leg, the foot pointed at an angle; a stiff ring or a trouser hem from the toes to
  the middle of the calf.

Scenes are named ``family:<family>/<garment>/<seed>`` (``family_scene_ref``); ``load_scene_ref`` loads
them and plain scene names or files alike.
"""
import numpy as np

from garment_insertion_ros.sim import geometry
from garment_insertion_ros.sim.garments import garment_defaults

FAMILY_GARMENTS = {
    'head': ('gown', 'scarf'),
    'hand': ('sleeve', 'jacket'),
    'forearm': ('sleeve', 'stiff_ring'),
    'leg': ('stiff_ring', 'trouser'),
}
REF_PREFIX = 'family:'
START_OFFSET = 1.0       # the grippers' midpoint starts this far (radii) before the body's tip
STEPS_PER_RADIUS = 4.0   # step budget: this many decisions per radius of travel (at least MIN_STEP_BUDGET)
MIN_STEP_BUDGET = 40


def _part(kind, size, position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0, 1.0)):
    return {'kind': kind, 'size': [float(v) for v in np.atleast_1d(size)],
            'position': [float(v) for v in position], 'orientation': [float(v) for v in orientation]}


def _along(direction):
    """Quaternion turning a primitive's local z axis (cylinders, capsules) onto ``direction``."""
    return tuple(geometry.quat_between((0, 0, 1), direction))


def _ellipsoid_surface(radii, direction):
    """The point of an ellipsoid (centred at 0) in a direction."""
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    return direction / np.sqrt(np.sum((direction / np.asarray(radii)) ** 2))


# ---------------------------------------------------------------- bodies (metres, body frame)
# Each builder returns (parts, tip, axis, target_depth, grasp): parts in metres in the body frame, the
# point where insertion starts (depth 0), the unit insertion direction, the target depth (m) and the
# direction the two grippers lie along.

def head_body(rng):
    """Skull centre at the origin, face towards +x, z up."""
    # Adult heads: circumference within about 6 % of the median (5th-95th percentile 53-60 cm), the
    # length-to-breadth ratio 0.73-0.88 (0.8 for aspect 1).
    size, aspect = rng.uniform(0.94, 1.06), rng.uniform(0.95, 1.05)
    skull = np.array([0.100 * aspect, 0.080 / aspect, 0.120]) * size
    parts = [_part('ellipsoid', skull)]
    ears = bool(rng.random() < 0.5)
    if ears:
        ear = np.array([0.012, 0.030, 0.034]) * rng.uniform(0.8, 1.1)
        for side in (1, -1):
            parts.append(_part('ellipsoid', ear, (0.0, side * (skull[1] + 0.001), -0.01 * size)))
    parts.append(_part('ellipsoid', np.array([0.025, 0.014, 0.026]) * size, (skull[0] * 0.94, 0.0, -0.02 * size)))
    parts.append(_part('cylinder', (0.055 * size, 0.17), (-0.01 * size, 0.0, -0.175 * size)))
    hair = rng.choice(['none', 'bun', 'ponytail'])
    if hair == 'bun':
        radius = rng.uniform(0.03, 0.045)
        elevation = np.deg2rad(rng.uniform(15, 55))
        direction = np.array([-np.cos(elevation), 0.0, np.sin(elevation)])
        parts.append(_part('sphere', radius, _ellipsoid_surface(skull, direction) + 0.5 * radius * direction))
    elif hair == 'ponytail':
        radius, length = rng.uniform(0.018, 0.026), rng.uniform(0.10, 0.16)
        elevation = np.deg2rad(rng.uniform(-5, 30))
        root = _ellipsoid_surface(skull, (-np.cos(elevation), 0.0, np.sin(elevation)))
        hang = np.deg2rad(rng.uniform(15, 40))           # from straight down, towards the back
        down = np.array([-np.sin(hang), 0.0, -np.cos(hang)])
        parts.append(_part('sphere', radius * 1.3, root))
        parts.append(_part('capsule', (radius, length), root + down * (length / 2 + radius), _along(down)))
    tip = np.array([0.0, 0.0, skull[2]])
    target = skull[2] + 0.01 * size                       # the ears' height below the skull top
    info = {'size': size, 'aspect': aspect, 'ears': ears, 'hair': str(hair)}
    return parts, tip, np.array([0.0, 0.0, -1.0]), target, np.array([0.0, 1.0, 0.0]), info


def _open_hand(rng, size):
    """Fingers along +x, palm facing -z, palm centre at the origin; returns (parts, fingertip x)."""
    along_x = _along((1, 0, 0))
    parts = [_part('box', np.array([0.045, 0.042, 0.014]) * size)]
    spread = np.deg2rad(rng.uniform(0, 8))
    tip = 0.0
    for index, (y, length) in enumerate(((0.031, 0.060), (0.011, 0.072), (-0.010, 0.068), (-0.030, 0.052))):
        angle = spread * (1.5 - index)
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        root = np.array([0.045, y, 0.0]) * size
        centre = root + direction * (length / 2 + 0.004) * size
        parts.append(_part('capsule', (0.009 * size, length * size), centre, _along(direction)))
        tip = max(tip, (centre + direction * (length / 2 + 0.009) * size)[0])
    thumb = np.deg2rad(rng.uniform(30, 60))
    direction = np.array([np.cos(thumb), np.sin(thumb), 0.0])
    root = np.array([0.012, 0.040, 0.0]) * size
    parts.append(_part('capsule', (0.011 * size, 0.045 * size), root + direction * 0.028 * size, _along(direction)))
    return parts, tip, {'hand': 'open', 'thumb_deg': float(np.rad2deg(thumb)), 'spread_deg': float(np.rad2deg(spread))}


def _fist(rng, size):
    """A closed fist: the palm, the curled fingers as a roll across it, the thumb folded over them."""
    parts = [_part('box', np.array([0.045, 0.042, 0.016]) * size)]
    roll = 0.022 * size
    parts.append(_part('capsule', (roll, 0.070 * size), (0.040 * size, 0.0, -0.008 * size), _along((0, 1, 0))))
    thumb = np.deg2rad(rng.uniform(-10, 25))              # how far the thumb's tip lies across the fingers
    direction = np.array([np.cos(thumb), -np.sin(thumb), -0.4])
    direction /= np.linalg.norm(direction)
    parts.append(_part('capsule', (0.011 * size, 0.035 * size), (0.035 * size, 0.030 * size, -0.022 * size),
                       _along(direction)))
    tip = 0.040 * size + roll
    return parts, tip, {'hand': 'fist', 'thumb_deg': float(np.rad2deg(thumb))}


def _hand(rng, size):
    return _fist(rng, size) if rng.random() < 0.5 else _open_hand(rng, size)


def hand_body(rng):
    """Open hand or fist on the wrist and forearm, palm centre at the origin; to the wrist."""
    size = rng.uniform(0.92, 1.08)
    parts, tip, info = _hand(rng, size)
    parts.append(_part('cylinder', (0.029 * size, 0.22), (-0.150 * size, 0.0, 0.0), _along((1, 0, 0))))
    tip_point = np.array([tip, 0.0, 0.0])
    target = tip - (-0.045 * size)
    info['size'] = size
    return parts, tip_point, np.array([-1.0, 0.0, 0.0]), target, np.array([0.0, 0.0, 1.0]), info


def forearm_body(rng):
    """The hand on a forearm that tapers from the elbow to the wrist, the elbow bent; to mid-forearm."""
    size = rng.uniform(0.92, 1.08)
    parts, tip, info = _hand(rng, size)
    along_x = _along((1, 0, 0))
    parts.append(_part('cylinder', (0.027 * size, 0.10 * size), (-0.085 * size, 0.0, 0.0), along_x))   # wrist
    girth = rng.uniform(0.9, 1.1)
    forearm = np.array([0.15 * size, 0.040 * size * girth, 0.034 * size * girth])
    parts.append(_part('ellipsoid', forearm, (-0.20 * size, 0.0, 0.0)))
    elbow = np.array([-0.32 * size, 0.0, 0.0])
    parts.append(_part('sphere', 0.042 * size, elbow))
    # The elbow bent: the start of the upper arm going up and back (only its start: the rest lies far beyond
    # the target, and a long body would spread the fixed number of body points thin over the hand).
    bend = np.deg2rad(rng.uniform(60, 110))
    upper = np.array([-np.cos(bend), 0.0, np.sin(bend)])
    parts.append(_part('capsule', (0.045 * size, 0.06 * size), elbow + upper * 0.05 * size, _along(upper)))
    target = tip - (-0.20 * size)
    info.update(size=size, girth=girth, elbow_deg=float(np.rad2deg(bend)))
    return parts, np.array([tip, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), target, np.array([0.0, 0.0, 1.0]), info


def leg_body(rng):
    """An extended leg along -x, the ankle at the origin, the foot pointed forward at an angle (toes up);
    to the middle of the calf."""
    size = rng.uniform(0.92, 1.08)
    point = np.deg2rad(rng.uniform(20, 50))               # foot angle from the leg's axis
    foot_direction = np.array([np.cos(point), 0.0, np.sin(point)])
    foot = np.array([0.035 * size, 0.045 * size, 0.115 * size])   # ellipsoid along its local z
    foot_centre = foot_direction * 0.085 * size + np.array([0.0, 0.0, -0.01 * size])
    parts = [_part('ellipsoid', foot, foot_centre, _along(foot_direction)),
             _part('sphere', 0.037 * size, (-0.005 * size, 0.0, -0.012 * size)),                       # heel
             _part('cylinder', (0.036 * size, 0.14 * size), (-0.06 * size, 0.0, 0.0), _along((1, 0, 0)))]  # ankle
    calf = np.array([0.20 * size, 0.055 * size * rng.uniform(0.9, 1.1), 0.058 * size])
    parts.append(_part('ellipsoid', calf, (-0.24 * size, 0.0, 0.0)))
    parts.append(_part('capsule', (0.052 * size, 0.12 * size), (-0.42 * size, 0.0, 0.0), _along((1, 0, 0))))  # knee
    tip = float(max((foot_centre + foot_direction * foot[2])[0], 0.0))
    target = tip - (-0.24 * size)
    info = {'size': size, 'foot_deg': float(np.rad2deg(point))}
    return parts, np.array([tip, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), target, np.array([0.0, 0.0, 1.0]), info


BUILDERS = {'head': head_body, 'hand': hand_body, 'forearm': forearm_body, 'leg': leg_body}


def _pose(family, rng):
    """Turn and tilt of the whole body (radians): the head turns about the vertical and tilts, the limbs
    roll about their own axis and tilt a little."""
    if family == 'head':
        return geometry.quat_from_euler(rng.uniform(-0.17, 0.17), rng.uniform(-0.26, 0.26), rng.uniform(-0.52, 0.52))
    return geometry.quat_from_euler(rng.uniform(-0.6, 0.6), rng.uniform(-0.17, 0.17), rng.uniform(-0.17, 0.17))


# ---------------------------------------------------------------- scenes

def family_scene_dict(family, garment, seed):
    """Scene dict (as a scene YAML would hold it) of one body of ``family`` dressed with ``garment``."""
    if family not in FAMILY_GARMENTS:
        raise ValueError(f'unknown body family {family!r}; known: {", ".join(FAMILY_GARMENTS)}')
    if garment not in FAMILY_GARMENTS[family]:
        raise ValueError(f'family {family!r} wears {", ".join(FAMILY_GARMENTS[family])}, not {garment!r}')
    kind = garment_defaults(garment)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xB0D7]))
    parts, tip, axis, target, grasp, info = BUILDERS[family](rng)
    orientation = _pose(family, rng)
    scale = float(kind['rest_radius'])
    rotation = geometry.quat_to_matrix(orientation)
    for part in parts:
        part['size'] = [v / scale for v in part['size']]
        part['position'] = [v / scale for v in part['position']]
    tip, axis, grasp = (rotation @ tip) / scale, rotation @ axis, rotation @ grasp
    grasp = grasp - (grasp @ axis) * axis
    travel = target / scale + START_OFFSET
    forces = kind['forces']
    # The rest of the garment hangs down and, for the head, back behind it (-x of the face).
    pull = np.array([0.0, 0.0, -1.0]) + forces['backward'] * (rotation @ np.array([-1.0, 0.0, 0.0])
                                                              if family == 'head' else -axis)
    camera_eye = tip - axis * 6.0
    up = np.cross(axis, grasp)
    return {
        'name': f'{family}_{garment}',
        'description': f'{family} family (seed {seed}: {info}) with a {garment}: {kind["description"]}',
        'scale': scale,
        'garment': {'kind': garment},
        'body': {'kind': 'primitives', 'parts': parts, 'orientation': [float(v) for v in orientation]},
        'body_points': 512,
        'opening': dict(kind['cloth'], columns=32, rows=4),
        'sim': {'strain_limit': float(kind['strain_limit'])},
        'grippers': {'centre': (tip - axis * START_OFFSET).tolist(), 'opening_normal': (-axis).tolist(),
                     'grasp_direction': grasp.tolist(), 'grasp_column': 0, 'position_variation': 0.25,
                     'rotation_variation_deg': 20.0},
        'force_injection': {'count': list(forces['count']), 'magnitude': list(forces['magnitude']),
                            'direction': pull.tolist(), 'direction_spread': forces['spread']},
        'camera': {'position': camera_eye.tolist(), 'target': tip.tolist(),
                   'up': (up if np.linalg.norm(up) > 1e-6 else np.array([1.0, 0.0, 0.0])).tolist()},
        'task': {'axis_origin': tip.tolist(), 'axis_direction': axis.tolist(), 'target_depth': target / scale,
                 'step_budget': int(max(MIN_STEP_BUDGET, np.ceil(STEPS_PER_RADIUS * travel / 0.3))),
                 'delta': 0.3},
        'family': {'family': family, 'seed': int(seed), **{k: v for k, v in info.items()}},
    }


def family_scene(family, garment, seed):
    from garment_insertion_ros.sim.scene import scene_from_dict
    values = family_scene_dict(family, garment, seed)
    values.pop('family')
    return scene_from_dict(values, source=family_scene_ref(family, garment, seed))


def family_scene_ref(family, garment, seed):
    return f'{REF_PREFIX}{family}/{garment}/{int(seed)}'


def parse_family_ref(ref):
    """(family, garment, seed) of a ``family:<family>/<garment>/<seed>`` reference."""
    try:
        family, garment, seed = ref[len(REF_PREFIX):].split('/')
        return family, garment, int(seed)
    except ValueError:
        raise ValueError(f'{ref!r}: a family scene is family:<family>/<garment>/<seed>') from None


def load_scene_ref(ref):
    """A Scene from a scene name, a scene file or a ``family:...`` reference."""
    if str(ref).startswith(REF_PREFIX):
        return family_scene(*parse_family_ref(ref))
    from garment_insertion_ros.sim.scene import load_scene
    return load_scene(ref)


def family_scenarios(family):
    """[(table label, scene reference without a seed)] of a family, one per garment it wears (e.g.
    ``head_gown``, ``family:head/gown``); ``trial_scene_ref`` adds each trial's seed. ``all``: every family."""
    families = list(FAMILY_GARMENTS) if family == 'all' else [family]
    unknown = [f for f in families if f not in FAMILY_GARMENTS]
    if unknown:
        raise ValueError(f'unknown body family {unknown[0]!r}; known: {", ".join(FAMILY_GARMENTS)}, all')
    return [(f'{f}_{garment}', f'{REF_PREFIX}{f}/{garment}') for f in families for garment in FAMILY_GARMENTS[f]]


def trial_scene_ref(ref, seed):
    """The scene of one trial: a family reference without a seed gets the trial's seed (a new body per
    trial); any other reference is returned as it is."""
    if str(ref).startswith(REF_PREFIX) and str(ref).count('/') == 1:
        return f'{ref}/{int(seed)}'
    return ref
