"""Garment kinds: what a scene's ``garment:`` section names, with the defaults each kind brings.

A garment is the opening a robot holds: its rest size (the opening radius in metres, which is also the
scene's ``scale``, the unit of the normalised simulator) and the strain it is permitted (how far its
edges may be stretched before it is damaged or hurts: a gown's cotton hem 20 %, a knitted scarf 50 %
or more, a stiff quilted armhole 15 %), and how far apart the two grasped points may be pulled, as a
stretch of the rest diameter (the permitted strain unless the kind says less: a knit may take 0.9 but is
held at most 50 % wider than it is). The controller and the command guard read them from the task; the
cloth and start settings below are what the body families (sim/families.py) dress with.

Scene file section (every key but ``kind`` optional; the kind's defaults fill the rest):

    garment:
      kind: gown               # gown | scarf | sleeve | jacket | stiff_ring | trouser
      permitted_strain: 0.2    # largest relative stretch the controller may put on the opening
      grasp_stretch: 0.2       # the grasped points at most (1 + this) rest diameters apart (default: as above)
      rest_radius: 0.13        # m; default: the scene's scale (the opening's radius at rest)
"""
import dataclasses

# Per kind: permitted strain (controller and guard), the real rest radius (m) and, for generated scenes,
# the cloth, the simulator's damage threshold, the rest of the garment pulling on the opening (force
# injection) and the step budget per radius of travel. The cloth values are those of the four paper scenes
# (config/scenes/*.yaml), where the kind comes from.
GARMENT_KINDS = {
    'gown': dict(
        description='hospital gown neck opening: wide, soft cotton, the rest of the gown pulls it down and back',
        permitted_strain=0.2, rest_radius=0.13, strain_limit=0.2,
        cloth=dict(height=0.25, mass=0.5, stretch_stiffness=500.0, bending_stiffness=20.0, damping=0.1,
                   friction=0.9),
        forces=dict(count=(4, 8), magnitude=(0.05, 0.25), backward=0.5, spread=0.4)),
    'scarf': dict(
        description='circular knitted scarf: narrow, elastic, light; smaller than the head it goes over',
        permitted_strain=0.9, grasp_stretch=0.5, rest_radius=0.085, strain_limit=0.9,
        cloth=dict(height=0.35, mass=0.3, stretch_stiffness=150.0, bending_stiffness=10.0, damping=0.1,
                   friction=0.9),
        forces=dict(count=(0, 2), magnitude=(0.0, 0.08), backward=0.0, spread=1.0)),
    'sleeve': dict(
        description='short gown sleeve: narrow, soft thin cotton, the gown hangs from it',
        permitted_strain=0.25, rest_radius=0.075, strain_limit=0.25,
        cloth=dict(height=0.25, mass=0.4, stretch_stiffness=300.0, bending_stiffness=5.0, damping=0.1,
                   friction=0.6),
        forces=dict(count=(2, 5), magnitude=(0.05, 0.2), backward=0.3, spread=0.5)),
    'jacket': dict(
        description='sleeveless jacket armhole: wide, stiff quilted fabric that keeps its shape',
        permitted_strain=0.15, rest_radius=0.12, strain_limit=0.15,
        cloth=dict(height=0.2, mass=0.6, stretch_stiffness=800.0, bending_stiffness=150.0, damping=0.2,
                   friction=0.5),
        forces=dict(count=(2, 5), magnitude=(0.05, 0.25), backward=0.3, spread=0.5)),
    'trouser': dict(
        description='trouser leg hem: wide, soft, the trouser hangs from it',
        permitted_strain=0.2, rest_radius=0.11, strain_limit=0.2,
        cloth=dict(height=0.25, mass=0.5, stretch_stiffness=500.0, bending_stiffness=20.0, damping=0.1,
                   friction=0.6),
        forces=dict(count=(2, 5), magnitude=(0.05, 0.2), backward=0.3, spread=0.5)),
}
GARMENT_KINDS['stiff_ring'] = dict(GARMENT_KINDS['jacket'],
                                   description='stiff ring (a jacket armhole, a brace): keeps its shape')


@dataclasses.dataclass(frozen=True)
class GarmentSpec:
    kind: str = ''
    permitted_strain: float = 0.0    # 0: not given (the guard's fixed range, no stretch check)
    rest_radius: float = 0.0         # m; 0: the scene's scale
    grasp_stretch: float = 0.0       # 0: the permitted strain

    def __post_init__(self):
        if self.kind and self.kind not in GARMENT_KINDS:
            raise ValueError(f'unknown garment kind {self.kind!r}; known: {", ".join(sorted(GARMENT_KINDS))}')
        if not (0.0 <= self.permitted_strain < 5.0):
            raise ValueError(f'garment permitted_strain must be in [0, 5), got {self.permitted_strain}')
        if self.rest_radius < 0:
            raise ValueError(f'garment rest_radius must be >= 0 m, got {self.rest_radius}')
        if not (0.0 <= self.grasp_stretch < 5.0):
            raise ValueError(f'garment grasp_stretch must be in [0, 5), got {self.grasp_stretch}')

    def normalised_rest_radius(self, scale):
        """The opening's rest radius in the scene's normalised units (1 when it is the scene's scale)."""
        return self.rest_radius / scale if self.rest_radius > 0 else 1.0


def garment_defaults(kind):
    if kind not in GARMENT_KINDS:
        raise ValueError(f'unknown garment kind {kind!r}; known: {", ".join(sorted(GARMENT_KINDS))}')
    return GARMENT_KINDS[kind]


def garment_from_dict(values):
    """A scene's ``garment:`` section -> GarmentSpec (the kind's permitted strain unless given)."""
    values = dict(values or {})
    if not values:
        return GarmentSpec()
    unknown = set(values) - {'kind', 'permitted_strain', 'rest_radius', 'grasp_stretch'}
    if unknown:
        raise ValueError(f'scene section \'garment\': unknown keys {sorted(unknown)}')
    kind = values.get('kind', '')
    if not kind:
        raise ValueError("scene section 'garment' needs a kind: " + ', '.join(sorted(GARMENT_KINDS)))
    defaults = garment_defaults(kind)
    permitted = float(values.get('permitted_strain', defaults['permitted_strain']))
    grasp = values.get('grasp_stretch', defaults.get('grasp_stretch', permitted))
    return GarmentSpec(kind=kind, permitted_strain=permitted, rest_radius=float(values.get('rest_radius', 0.0)),
                       grasp_stretch=min(float(grasp), permitted))


def task_garment_fields(scene):
    """The garment fields of a control Task (interface.Task) for ``scene``, in its normalised units."""
    garment = scene.garment
    return dict(garment_kind=garment.kind, rest_radius=garment.normalised_rest_radius(scene.scale),
                permitted_strain=garment.permitted_strain, grasp_stretch=garment.grasp_stretch)
