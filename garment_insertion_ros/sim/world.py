"""One PyBullet deformable world: the ring cloth, two kinematic grippers, force-injection helpers and a
body, static or moved kinematically along a BodyMotion (sim/body_motion.py). Knows how to move the grippers
and the body and settle; knows nothing about data sets or scenes.

Measured PyBullet behaviour this relies on (see /work/shared/NOTES.md):
- mass-spring cloth from an .obj keeps the vertex order as node order;
- soft-body applyExternalForce is ignored, so forces go through small dynamic helper spheres anchored to
  the nodes (mass >= node mass, gravity compensated, filtered out of collisions);
- sleeping must be disabled or a gripper drags only its anchored nodes;
- blow-ups never give NaN: the edge strain is what reveals them;
- a mass-0 body given a base velocity is integrated by stepSimulation and its velocity enters the contacts:
  a moving body set to its pose and velocity before every step pushes the cloth (measured: a head moved
  at 0.3 units/s by pose resets alone left 6 ring nodes inside it, with the velocity 1).
"""
import dataclasses
import os
import tempfile

import numpy as np
import pybullet as p

from garment_insertion_ros.sim import body_motion, geometry, ring as ringmod
from garment_insertion_ros.sim.bodies import spawn

RING_COLOUR = (0.85, 0.15, 0.1, 1.0)
GRIPPER_COLOUR = (0.95, 0.8, 0.1, 1.0)

# Segmentation classes (CameraFrame.segmentation): what the perception side separates.
SEG_BACKGROUND, SEG_GARMENT, SEG_BODY, SEG_GRIPPER = 0, 1, 2, 3


@dataclasses.dataclass
class SimParams:
    # Defaults chosen by measurement at 32 x 4 nodes (README, "Simulator performance"): 1/500 is stable
    # at 128 nodes (it is not at 448, NOTES.md) and halves the cost of 1/1000.
    time_step: float = 1.0 / 500
    gravity: float = 9.81
    move_speed: float = 2.0             # gripper speed during a kinematic move (units/s); the settle follows
    settle_speed: float = 0.1           # settled when the fastest node is slower than this (units/s)
    settle_check_every: int = 10        # steps between speed checks (mesh reads cost Python time)
    settle_max_steps: int = 300         # cap on settling after a move (0.6 s of simulated time)
    strain_limit: float = 0.15          # max |edge length / rest - 1| before a state counts as blown up
    gripper_radius: float = 0.05        # visual only: grippers have no collision shape
    helper_mass_ratio: float = 2.0      # force-injection helper mass / node mass (must be >= 1, NOTES.md)
    helper_radius: float = 0.01         # sets the helper's inertia only (it never collides)

    @classmethod
    def from_dict(cls, values):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f'unknown simulation parameters: {sorted(unknown)}')
        return cls(**values)


@dataclasses.dataclass
class InjectedForce:
    """A constant force (normalised units) on one ring node, held fixed during a rollout."""
    node: int
    force: tuple


@dataclasses.dataclass
class MoveResult:
    blowup: bool
    sim_steps: int
    settle_steps: int
    settled: bool
    max_strain: float
    contacts: int


class ClothWorld:
    """A freshly built world. ``ring_pose`` places the rest-shape tube; ``initial_nodes`` (optional,
    (nodes, 3) world positions) replaces the rest shape before grasping, e.g. a cached hanging shape."""

    def __init__(self, ring_params, sim_params, body=None, ring_position=(0, 0, 0), ring_orientation=(0, 0, 0, 1),
                 gripper_column=0, initial_nodes=None, forces=(), mesh_dir=None):
        self.ring = ring_params
        self.sim = sim_params
        self.body_spec = body
        self._own_dir = mesh_dir is None
        self._mesh_dir = mesh_dir or tempfile.mkdtemp(prefix='garment_ring_')
        self.client = p.connect(p.DIRECT)
        self._rest_edges = ringmod.ring_edges(ring_params)
        rest = ringmod.ring_vertices(ring_params)
        self._rest_lengths = np.linalg.norm(rest[self._rest_edges[:, 0]] - rest[self._rest_edges[:, 1]], axis=1)
        self.steps = 0                   # simulator steps since the world was built
        self._build(ring_position, ring_orientation, gripper_column, initial_nodes, forces)
        self.kinematic_body = KinematicBody(self.client, self.body_ids, self.sim.time_step)

    # ------------------------------------------------------------ construction
    def _build(self, ring_position, ring_orientation, gripper_column, initial_nodes, forces):
        c = self.client
        p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD, physicsClientId=c)
        p.setGravity(0, 0, -self.sim.gravity, physicsClientId=c)       # before loadSoftBody (NOTES.md)
        p.setTimeStep(self.sim.time_step, physicsClientId=c)
        obj = ringmod.write_ring_obj(self.ring, self._mesh_dir)
        r = self.ring
        self.cloth = p.loadSoftBody(
            obj, basePosition=list(ring_position), baseOrientation=list(ring_orientation), mass=r.mass,
            collisionMargin=r.collision_margin, useMassSpring=1, useBendingSprings=1, useNeoHookean=0,
            springElasticStiffness=r.stretch_stiffness, springBendingStiffness=r.bending_stiffness,
            springDampingStiffness=r.damping, springDampingAllDirections=1, frictionCoeff=r.friction,
            useSelfCollision=0, physicsClientId=c)
        p.changeDynamics(self.cloth, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
        p.changeVisualShape(self.cloth, -1, rgbaColor=RING_COLOUR, flags=p.VISUAL_SHAPE_DOUBLE_SIDED,
                            physicsClientId=c)
        if initial_nodes is not None:
            p.resetMeshData(self.cloth, vertices=np.asarray(initial_nodes, float).tolist(), physicsClientId=c)
        self.body_ids = spawn(c, self.body_spec) if self.body_spec is not None else []
        self.gripper_columns = (gripper_column % r.columns, ringmod.opposite_column(r, gripper_column))
        self.grippers, self._anchors = [], []
        nodes = self.node_positions()
        visual = p.createVisualShape(p.GEOM_SPHERE, radius=self.sim.gripper_radius, rgbaColor=GRIPPER_COLOUR,
                                     physicsClientId=c)
        for column in self.gripper_columns:
            held = ringmod.column_vertices(r, column)
            gripper = p.createMultiBody(0, -1, visual, nodes[held].mean(axis=0).tolist(), physicsClientId=c)
            self.grippers.append(gripper)
            self._anchors.append([p.createSoftBodyAnchor(self.cloth, v, gripper, -1, physicsClientId=c)
                                  for v in held])
        self.forces = list(forces)
        held_nodes = {v for column in self.gripper_columns for v in ringmod.column_vertices(r, column)}
        if any(f.node in held_nodes for f in self.forces):
            # A helper anchored to a node a gripper also holds fights the kinematic anchor and explodes.
            raise ValueError('injected forces must act on nodes that no gripper holds')
        self._helpers = []
        helper_mass = self.sim.helper_mass_ratio * r.node_mass   # lighter ones push the node the wrong way
        for injected in self.forces:
            shape = p.createCollisionShape(p.GEOM_SPHERE, radius=self.sim.helper_radius, physicsClientId=c)
            helper = p.createMultiBody(helper_mass, shape, -1, nodes[injected.node].tolist(), physicsClientId=c)
            p.setCollisionFilterGroupMask(helper, -1, 0, 0, physicsClientId=c)
            p.changeDynamics(helper, -1, linearDamping=0, angularDamping=0,
                             activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
            p.createSoftBodyAnchor(self.cloth, injected.node, helper, -1, physicsClientId=c)
            lift = np.array([0.0, 0.0, helper_mass * self.sim.gravity])   # the helper's own weight cancelled
            self._helpers.append((helper, (np.asarray(injected.force, float) + lift).tolist()))

    # ------------------------------------------------------------ state
    def node_positions(self):
        _, positions = p.getMeshData(self.cloth, -1, flags=p.MESH_DATA_SIMULATION_MESH, physicsClientId=self.client)
        return np.asarray(positions, dtype=np.float64)

    def opening_points(self):
        return ringmod.opening_points(self.node_positions(), self.ring)

    def gripper_positions(self):
        return np.array([p.getBasePositionAndOrientation(g, physicsClientId=self.client)[0] for g in self.grippers])

    def max_strain(self, nodes=None):
        nodes = self.node_positions() if nodes is None else nodes
        if not np.all(np.isfinite(nodes)):
            return float('inf')
        lengths = np.linalg.norm(nodes[self._rest_edges[:, 0]] - nodes[self._rest_edges[:, 1]], axis=1)
        return float(np.max(np.abs(lengths / self._rest_lengths - 1.0)))

    def contact_count(self):
        if not self.body_ids:
            return 0
        return len(p.getContactPoints(bodyA=self.cloth, physicsClientId=self.client))

    # ------------------------------------------------------------ actions
    @property
    def sim_time(self):
        """Simulated seconds since the world was built."""
        return self.steps * self.sim.time_step

    def _step(self):
        self.kinematic_body.before_step()
        for helper, force in self._helpers:
            # World frame at the helper's centre: the direction must not turn if the helper spins.
            where, _ = p.getBasePositionAndOrientation(helper, physicsClientId=self.client)
            p.applyExternalForce(helper, -1, force, where, p.WORLD_FRAME, physicsClientId=self.client)
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1

    def advance(self, steps):
        """Step a fixed number of times (grippers held where they are)."""
        for _ in range(int(steps)):
            self._step()

    def _set_grippers(self, positions):
        for gripper, position in zip(self.grippers, positions):
            if gripper is not None:
                p.resetBasePositionAndOrientation(gripper, list(position), [0, 0, 0, 1], physicsClientId=self.client)

    def move_grippers(self, targets, settle=True):
        """Kinematic straight-line move of both grippers to ``targets`` (2, 3), then settle."""
        start = self.gripper_positions()
        targets = np.asarray(targets, float)
        distance = float(np.max(np.linalg.norm(targets - start, axis=1)))
        move_steps = max(1, int(np.ceil(distance / (self.sim.move_speed * self.sim.time_step))))
        for i in range(1, move_steps + 1):
            self._set_grippers(start + (targets - start) * (i / move_steps))
            self._step()
        settle_steps, settled = self.settle() if settle else (0, False)
        strain = self.max_strain()
        return MoveResult(blowup=not strain <= self.sim.strain_limit, sim_steps=move_steps + settle_steps,
                          settle_steps=settle_steps, settled=settled, max_strain=strain,
                          contacts=self.contact_count())

    def settle(self, max_steps=None, min_steps=0):
        """Step until the fastest node is slower than ``settle_speed`` (or the cap); returns (steps, settled).

        ``min_steps`` first lets slow influences act (a force switched on at rest starts at zero speed)."""
        max_steps = self.sim.settle_max_steps if max_steps is None else max_steps
        every = self.sim.settle_check_every
        threshold = self.sim.settle_speed * every * self.sim.time_step
        steps = min(int(min_steps), int(max_steps))
        self.advance(steps)
        previous = self.node_positions()
        while steps < max_steps:
            for _ in range(every):
                self._step()
            steps += every
            current = self.node_positions()
            moved = np.max(np.abs(current - previous))
            if not np.isfinite(moved) or moved > 10.0:
                return steps, False        # exploding: no point in settling further
            if moved < threshold:
                return steps, True
            previous = current
        return steps, False

    def release(self, which=(0, 1)):
        """Open the given grippers: remove their anchors (the cloth then falls freely from them)."""
        for index in np.atleast_1d(which):
            for anchor in self._anchors[index]:
                p.removeConstraint(anchor, physicsClientId=self.client)
            self._anchors[index] = []

    def close(self):
        if self.client is not None:
            p.disconnect(self.client)
            self.client = None
        if self._own_dir:
            for name in os.listdir(self._mesh_dir):
                os.remove(os.path.join(self._mesh_dir, name))
            os.rmdir(self._mesh_dir)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class KinematicBody:
    """Moves the world's body (its PyBullet parts) along a displacement over time.

    Before every simulator step the parts are set to the displacement at the body clock's time and given
    the velocity that carries them to the next step's pose, so the cloth is pushed, never passed through.
    The clock either follows the simulation (``clock='sim'``: one time step per step) or is driven from
    outside (``clock='external'``: ``schedule(t, steps)`` spreads the way to time ``t`` over the next
    ``steps`` steps and the body stands still afterwards), e.g. by the fake robot's own time.

    With no motion (or a static one) it does nothing at all: results are exactly those of a static body."""

    def __init__(self, client, body_ids, time_step):
        self.client, self.ids, self.dt = client, list(body_ids), float(time_step)
        rest = [p.getBasePositionAndOrientation(i, physicsClientId=client) for i in self.ids]
        self.rest_positions = np.array([position for position, _ in rest], float).reshape(-1, 3)
        self.rest_quaternions = [np.asarray(q, float) for _, q in rest]
        self._cached = (None, None)      # (body time, displacement): the last step's "then" is this one's "now"
        self.motion = None
        self.clock = 'sim'
        self.time = 0.0                  # body clock (s) since the current motion was set
        self._base = np.eye(4)           # displacement when the current motion was set
        self._schedule = None            # external clock: [target time, steps left]
        self._still = True               # parts at rest with zero velocity

    @property
    def active(self):
        return self.motion is not None

    def set_motion(self, motion, clock='sim'):
        """Follow ``motion`` (BodyMotion or None) from the current pose, its clock restarting at 0."""
        if clock not in ('sim', 'external'):
            raise ValueError(f"body clock must be 'sim' or 'external', got {clock!r}")
        self._base = self.displacement()
        self._cached = (None, None)
        self.motion = None if motion is None or motion.is_static or not self.ids else motion
        self.clock, self.time, self._schedule = clock, 0.0, None
        if not self._still:
            self._place(self._base, self._base)       # stop where it is
            self._still = True

    def schedule(self, time, steps):
        """External clock: reach body time ``time`` (s) over the next ``steps`` simulator steps."""
        self._schedule = [max(float(time), self.time), max(1, int(steps))]

    @property
    def pending_steps(self):
        return self._schedule[1] if self._schedule is not None else 0

    def displacement(self, time=None):
        """4x4 from the rest pose (world built) to the pose at body time ``time`` (default: now)."""
        if self.motion is None:
            return self._base.copy()
        time = self.time if time is None else time
        cached_time, cached = self._cached
        if cached_time != time:
            cached = self._base @ self.motion.displacement(time)
            self._cached = (time, cached)
        return cached.copy()

    def _next_time(self):
        if self.clock == 'sim':
            return self.time + self.dt
        if self._schedule is None:
            return self.time
        target, left = self._schedule
        following = self.time + (target - self.time) / left
        self._schedule = [target, left - 1] if left > 1 else None
        return target if left == 1 else following

    def before_step(self):
        following = self._next_time()
        if self.motion is None:
            self.time = following        # the clock runs; nothing in PyBullet is touched
            return
        if following == self.time and self._still:
            return
        now, then = self.displacement(), self.displacement(following)
        self._place(now, then)
        self._still = following == self.time
        self.time = following

    def _place(self, now, then):
        delta_rotation = then[:3, :3] @ now[:3, :3].T
        angular = (body_motion.rotation_vector(delta_rotation) / self.dt).tolist()
        here = body_motion.transform(now, self.rest_positions)
        velocity = (body_motion.transform(then, self.rest_positions) - here) / self.dt
        turn = geometry.matrix_to_quat(now[:3, :3])
        for index, part in enumerate(self.ids):
            quaternion = geometry.quat_multiply(turn, self.rest_quaternions[index])
            p.resetBasePositionAndOrientation(part, here[index].tolist(), quaternion.tolist(),
                                              physicsClientId=self.client)
            p.resetBaseVelocity(part, velocity[index].tolist(), angular, physicsClientId=self.client)


def hanging_template(ring_params, sim_params, max_settle_steps=6000):
    """Node positions of the ring hanging from its two grippers at rest (grippers at (+-radius, 0, 0),
    grasping columns 0 and columns/2), settled once: reused for every rollout so that each episode does
    not pay seconds of settling from the flat rest shape.

    Raises ValueError when the cloth does not come to rest in a sane shape (an edge strained past
    ``sim_params.strain_limit``): some stiff cloths blow up in PyBullet's mass-spring model (e.g. bending
    stiffness 150 with stretch stiffness 800 at damping 0.1), and every rollout started from such a shape
    would end as a blow-up."""
    quiet = dataclasses.replace(sim_params, settle_speed=min(sim_params.settle_speed, 0.02))
    with ClothWorld(ring_params, quiet) as world:
        world.settle(max_settle_steps)
        nodes = world.node_positions()
        grippers = world.gripper_positions()
        strain = world.max_strain(nodes)
    if not strain <= sim_params.strain_limit:
        raise ValueError(f'the ring {ring_params} does not hang stably from its grippers: largest edge strain '
                         f'{strain:.3f} after settling, above strain_limit {sim_params.strain_limit:g}; change its '
                         f'stiffness or damping')
    return nodes - grippers.mean(axis=0)


def place_template(template, ring_params, gripper_column, centre, yaw):
    """Rotate the hanging template so that ``gripper_column`` takes the role of column 0, then yaw it about
    z and move the gripper midpoint to ``centre``. Returns (nodes, rest-shape position, orientation)."""
    shift = gripper_column % ring_params.columns
    grid = template.reshape(ring_params.rows, ring_params.columns, 3)
    # Node (row, shift + k) must take the place of template node (row, k): rolling the columns and rotating
    # the template by the column's angle keeps the mesh's rest geometry consistent.
    angle = 2 * np.pi * shift / ring_params.columns
    rolled = np.roll(grid, shift, axis=1).reshape(-1, 3)
    q = geometry.quat_from_axis_angle((0, 0, 1), yaw + angle)
    nodes = geometry.transform_points(rolled, centre, q)
    return nodes, tuple(np.asarray(centre, float)), tuple(geometry.quat_from_axis_angle((0, 0, 1), yaw))
