"""Candidate bimanual actions of fixed step length (Sec. VI: "random candidate actions of fixed step delta").

Design: each gripper independently moves exactly ``delta`` in a direction drawn uniformly on the unit
sphere (normalised Gaussian), which matches the data the dynamics model was trained on (random
displacements of fixed size for both end-effectors) and covers moving together, apart, twisting and
tilting the opening alike.
"""
import numpy as np


def sample_candidates(rng, grippers, n_candidates, delta):
    """(n_candidates, 2, 3) targets: grippers (2, 3) each displaced by delta in a uniform random direction."""
    directions = rng.standard_normal((n_candidates, 2, 3))
    norms = np.linalg.norm(directions, axis=-1, keepdims=True)
    directions /= np.maximum(norms, 1e-12)
    return np.asarray(grippers, dtype=np.float64)[None] + delta * directions
