"""Scene files (config/scenes/*.yaml): body, opening (ring) parameters, scale, gripper start and its
seeded variation, force injection, camera and task, all in normalised units (opening radius 1) except
``scale`` (the real opening radius in metres) and the camera's metric settings.
"""
import dataclasses
import os

import numpy as np
import yaml

from garment_insertion_ros.ros.paths import package_file_candidates
from garment_insertion_ros.sim import bodies, geometry
from garment_insertion_ros.sim.body_motion import MotionSpec
from garment_insertion_ros.sim.camera import CameraSpec
from garment_insertion_ros.sim.garments import GarmentSpec, garment_from_dict
from garment_insertion_ros.sim.primitives import Primitive
from garment_insertion_ros.sim.ring import RingParams
from garment_insertion_ros.sim.world import SimParams


@dataclasses.dataclass
class GripperStart:
    centre: tuple = (0.0, 0.0, 2.0)           # midpoint between the grippers
    opening_normal: tuple = (0.0, 0.0, 1.0)   # ring axis at the start (the head: vertical)
    grasp_direction: tuple = (0.0, 1.0, 0.0)  # from gripper 1 to gripper 0, in the ring plane
    grasp_column: int = 0                     # ring column held by gripper 0 (gripper 1: the opposite one)
    position_variation: float = 0.0           # seeded uniform offset of the centre per axis (+-)
    rotation_variation_deg: float = 0.0       # seeded rotation about the opening normal (+-)
    settle_steps: int = 2000                  # settle cap after grasping, before the first observation


@dataclasses.dataclass
class ForceInjection:
    """Constant forces on random free ring nodes standing in for the rest of the garment (paper Sec. V)."""
    count: tuple = (0, 0)                     # inclusive range of the number of forces
    magnitude: tuple = (0.0, 0.0)             # range of each force's magnitude (normalised units)
    direction: tuple = (0.0, 0.0, -1.0)       # mean direction (e.g. the rest of a gown hanging down)
    direction_spread: float = 1.0             # 0: exactly ``direction``; 1 and more: close to random


@dataclasses.dataclass
class TaskSpec:
    axis_origin: tuple = (0.0, 0.0, 0.0)
    axis_direction: tuple = (0.0, 0.0, -1.0)
    target_depth: float = 1.0
    step_budget: int = 40
    delta: float = 0.3                        # controller step size (normalised)
    # the command guard's largest gripper distance for this garment (normalised; 0: control.yaml's):
    # how far apart the grasped points may be pulled (an elastic scarf stretches, a gown does not)
    gripper_distance_max: float = 0.0


@dataclasses.dataclass
class Scene:
    name: str
    scale: float
    body: bodies.BodySpec
    ring: RingParams
    sim: SimParams
    grippers: GripperStart
    forces: ForceInjection
    camera: CameraSpec
    task: TaskSpec
    body_points: int = 512
    description: str = ''
    source: str = ''
    motion: MotionSpec = dataclasses.field(default_factory=MotionSpec)   # the body's motion (sim/body_motion.py)
    garment: GarmentSpec = dataclasses.field(default_factory=GarmentSpec)   # kind, permitted strain, rest size
    # cameras beside the body whose view of the band perception adds where the scene camera sees too
    # little of it (perception/pipeline.py extra_band_points)
    extra_cameras: tuple = ()

    def to_dict(self):
        out = dataclasses.asdict(self)
        out['body'] = self.body.to_dict()
        return out


def _tuples(values):
    return {k: tuple(v) if isinstance(v, list) else v for k, v in (values or {}).items()}


def _build(cls, values, section):
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = set(values or {}) - known
    if unknown:
        raise ValueError(f'scene section {section!r}: unknown keys {sorted(unknown)}')
    return cls(**_tuples(values))


def _orientation(d):
    if 'orientation' in d:
        return tuple(d['orientation'])
    roll, pitch, yaw = np.deg2rad(d.get('rpy_deg', (0, 0, 0)))
    return tuple(geometry.quat_from_euler(roll, pitch, yaw))


def body_from_dict(d, scale, base_dir='.'):
    """Body section -> BodySpec. ``kind``: head (``ears``: true by default) | hand (real manikin sizes / scale), cylinder | sphere |
    box (``size`` as in Primitive), primitives (a list), mesh (``path``, ``mesh_scale``: mesh units to
    normalised, ``concave``, ``collision``: decomposed | simplified | exact, see sim/meshio.py)."""
    d = dict(d)
    kind = d.get('kind')
    position = tuple(d.get('position', (0, 0, 0)))
    orientation = _orientation(d)
    if kind == 'head':
        return bodies.head_body(scale, position, orientation, ears=bool(d.get('ears', True)))
    if kind == 'hand':
        return bodies.hand_body(scale, position, orientation)
    if kind in ('cylinder', 'sphere', 'box'):
        return bodies.BodySpec(kind, [Primitive(kind, tuple(d['size']))], position, orientation)
    if kind == 'primitives':
        return bodies.BodySpec('compound', [Primitive(**_tuples(p)) for p in d['parts']], position, orientation)
    if kind == 'mesh':
        path = d['path'] if os.path.isabs(d['path']) else os.path.join(base_dir, d['path'])
        return bodies.mesh_body(path, d.get('mesh_scale', 1.0), position, orientation, d.get('concave', True),
                                d.get('collision', 'decomposed'))
    raise ValueError(f'unknown body kind {kind!r}')


def scene_from_dict(d, base_dir='.', source=''):
    d = dict(d)
    scale = float(d['scale'])
    ring = dict(d.get('opening', {}))
    if ring.pop('radius', 1.0) != 1.0:
        raise ValueError('opening.radius must be 1: scenes are normalised by the opening radius (use scale)')
    return Scene(
        name=d.get('name', os.path.splitext(os.path.basename(source))[0] if source else 'scene'),
        scale=scale,
        body=body_from_dict(d['body'], scale, base_dir),
        ring=RingParams.from_dict(ring),
        sim=SimParams.from_dict(d.get('sim', {})),
        grippers=_build(GripperStart, d.get('grippers'), 'grippers'),
        forces=_build(ForceInjection, d.get('force_injection'), 'force_injection'),
        camera=CameraSpec.from_dict(d.get('camera', {})),
        task=_build(TaskSpec, d.get('task'), 'task'),
        body_points=int(d.get('body_points', 512)),
        description=d.get('description', ''),
        source=source,
        motion=MotionSpec.from_dict(d.get('motion')),
        garment=garment_from_dict(d.get('garment')),
        extra_cameras=tuple(CameraSpec.from_dict(c) for c in d.get('extra_cameras') or ()),
    )


def scene_directories():
    """Every shipped config/scenes folder, in the package's lookup order (ros/paths.py)."""
    return [str(path) for path in package_file_candidates('config/scenes')]


def available_scenes():
    names = set()
    for directory in scene_directories():
        if os.path.isdir(directory):
            names.update(os.path.splitext(f)[0] for f in os.listdir(directory) if f.endswith('.yaml'))
    return sorted(names)


def resolve_scene_path(name_or_path):
    if os.path.isfile(name_or_path):
        return os.path.abspath(name_or_path)
    for directory in scene_directories():
        path = os.path.join(directory, name_or_path + '.yaml')
        if os.path.isfile(path):
            return path
    raise FileNotFoundError(f'no scene {name_or_path!r}: not a file, and not one of {available_scenes()}')


def load_scene(name_or_path):
    """Load a scene by name (``scarf_head`` -> config/scenes/scarf_head.yaml) or by file path."""
    path = resolve_scene_path(name_or_path)
    with open(path) as f:
        values = yaml.safe_load(f)
    return scene_from_dict(values, os.path.dirname(path), path)
