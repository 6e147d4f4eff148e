"""Candidate bimanual actions of fixed step length (Sec. VI: "random candidate actions of fixed step delta").

Design: each gripper independently moves exactly ``delta`` in a direction drawn uniformly on the unit
sphere (normalised Gaussian), which matches the data the dynamics model was trained on (random
displacements of fixed size for both end-effectors) and covers moving together, apart, twisting and
tilting the opening alike.

The cross-entropy method (``optimiser: cem`` in the MPC) draws later rounds around the best candidates so
far: ``gaussian_candidates`` samples each gripper's direction from a Gaussian and keeps the step length.
"""
import numpy as np


def sample_candidates(rng, grippers, n_candidates, delta):
    """(n_candidates, 2, 3) targets: grippers (2, 3) each displaced by delta in a uniform random direction."""
    directions = rng.standard_normal((n_candidates, 2, 3))
    norms = np.linalg.norm(directions, axis=-1, keepdims=True)
    directions /= np.maximum(norms, 1e-12)
    return np.asarray(grippers, dtype=np.float64)[None] + delta * directions


def gaussian_candidates(rng, grippers, n_candidates, delta, mean, std):
    """(n_candidates, 2, 3) targets: each gripper displaced by delta along a direction drawn from
    N(mean, std) (both (2, 3), in units of delta) and normalised, so the step length stays fixed."""
    directions = np.asarray(mean, dtype=np.float64)[None] + np.asarray(std, dtype=np.float64)[None] * \
        rng.standard_normal((n_candidates, 2, 3))
    norms = np.linalg.norm(directions, axis=-1, keepdims=True)
    directions /= np.maximum(norms, 1e-12)
    return np.asarray(grippers, dtype=np.float64)[None] + delta * directions
