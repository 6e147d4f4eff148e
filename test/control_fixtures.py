"""Hand-made geometry and an analytic stand-in for the dynamics model, for the control tests only.

The fake world: the opening is a horizontal circle through the two gripper points (centre their midpoint,
radius half their distance); it ignores the body. ``RingPredictor`` predicts exactly that world, and
``ZeroDisplacementPredictor`` is the deliberately useless model (the opening never moves).
"""
import numpy as np

from garment_insertion_ros.control.interface import Observation, Task

N_OPENING = 32


def cylinder_cloud(radius=0.5, top=0.0, length=2.5, center=(0.0, 0.0), n_around=40, n_along=16):
    """Surface points of a vertical cylinder from z=top down to z=top-length (with a cap on top)."""
    theta = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(top, top - length, n_along)
    t, zz = np.meshgrid(theta, z)
    side = np.stack([center[0] + radius * np.cos(t.ravel()), center[1] + radius * np.sin(t.ravel()), zz.ravel()], -1)
    r = np.linspace(0, radius, 5)[1:-1]
    rr, tt = np.meshgrid(r, theta[::2])
    cap = np.stack([center[0] + rr.ravel() * np.cos(tt.ravel()), center[1] + rr.ravel() * np.sin(tt.ravel()),
                    np.full(rr.size, top)], -1)
    return np.concatenate([side, cap])


def ring(center, radius=1.0, n=N_OPENING, phase=0.0):
    theta = phase + np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([center[0] + radius * np.cos(theta), center[1] + radius * np.sin(theta),
                     np.full(n, float(center[2]))], -1)


def ring_through(grippers, n=N_OPENING):
    """(B, n, 3) horizontal circles through gripper pairs (B, 2, 3); point 0 sits at gripper 0."""
    grippers = np.asarray(grippers, dtype=np.float64)
    centre = grippers.mean(axis=1)
    offset = grippers[:, 0, :2] - centre[:, :2]
    radius = np.linalg.norm(offset, axis=-1)
    phase = np.arctan2(offset[:, 1], offset[:, 0])
    theta = phase[:, None] + np.linspace(0, 2 * np.pi, n, endpoint=False)[None]
    return np.stack([centre[:, :1] + radius[:, None] * np.cos(theta),
                     centre[:, 1:2] + radius[:, None] * np.sin(theta),
                     np.repeat(centre[:, 2:3], n, axis=1)], -1)


class RingPredictor:
    calls = 0

    def predict(self, opening, body, grippers, targets):
        self.calls += 1
        return ring_through(targets, n=len(opening))


class ZeroDisplacementPredictor:
    def predict(self, opening, body, grippers, targets):
        return np.repeat(np.asarray(opening)[None], len(targets), axis=0)


def head_task(target_depth=1.5):
    """Insert from above along -z; depth 0 at the cylinder's top (z=0)."""
    return Task(axis_origin=[0, 0, 0], axis_direction=[0, 0, -1], target_depth=target_depth, name='fake',
                step_budget=40)


def start_observation(body, offset=(0.8, 0.3), height=0.8):
    grippers = np.array([[offset[0] - 1.0, offset[1], height], [offset[0] + 1.0, offset[1], height]])
    return Observation(ring_through(grippers[None])[0], body, grippers)


def run_fake_episode(controller, body, task, success_rule, offset=(0.8, 0.3), seed=0):
    """Closed loop in the fake world; returns (success, steps)."""
    controller.reset(seed)
    obs = start_observation(body, offset)
    for step in range(task.step_budget):
        decision = controller.act(obs)
        if decision.targets is None:
            continue
        grippers = decision.targets
        obs = Observation(ring_through(grippers[None])[0], body, grippers)
        if success_rule.assess(obs.opening).success:
            return True, step + 1
    return False, task.step_budget


class FakeStep:
    def __init__(self, blowup=False, strain=0.0):
        self.blowup, self.sim_steps, self.max_strain = blowup, 1, strain


class FakeRingEnv:
    """InsertionEnv stand-in over the fake world: seeded start offset above a cylinder."""

    def __init__(self, body=None, blowup_after=None, strain=float('inf')):
        self.body = cylinder_cloud(radius=0.5) if body is None else body
        self.blowup_after, self.strain = blowup_after, strain
        self.start_offset, self.start_height = None, 0.8
        self.grippers = None
        self.moves = 0

    def reset(self, seed):
        rng = np.random.default_rng(seed)
        offset = rng.uniform(-0.8, 0.8, 2) if self.start_offset is None else self.start_offset
        self.grippers = start_observation(self.body, offset, self.start_height).grippers
        self.moves = 0

    def opening_points(self):
        return ring_through(self.grippers[None])[0]

    def body_points(self):
        return self.body

    def gripper_positions(self):
        return self.grippers.copy()

    def move_grippers(self, targets):
        self.grippers = np.asarray(targets, dtype=np.float64).copy()
        self.moves += 1
        return FakeStep(blowup=self.blowup_after is not None and self.moves >= self.blowup_after,
                        strain=self.strain)
