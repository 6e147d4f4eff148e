"""The dynamics API the MPC uses (docs/architecture.md):

    Predictor.from_checkpoint(path, scale=...).predict(opening (N_o,3), body (N_b,3), grippers (2,3),
                                                       targets (B,2,3)) -> (B, N_o, 3)

Inputs are in metres when ``scale`` (the real opening radius) is given, normalised units by default;
outputs come back in the same units. Centring on the body's point centroid and scaling happen here.
ARGCN goes through the fast batched path (fast.py); the baselines build one graph per candidate.
"""
import numpy as np
import torch

from garment_insertion_ros.dynamics.checkpoint import load_model
from garment_insertion_ros.dynamics.fast import FastARGCN
from garment_insertion_ros.dynamics.graph import build_graph, centre_of, dense_adjacency, radius_pairs
from garment_insertion_ros.dynamics.graph_dataset import batch_to, collate_graphs


class Predictor:
    def __init__(self, model, model_name, graph_config, scale=1.0, dtype=torch.float32, chunk_size=256,
                 native=None):
        """``native``: ARGCN's compiled attention kernel (None: when built; False: the torch path)."""
        if not scale > 0:
            raise ValueError(f'scale (real opening radius in metres) must be > 0, got {scale}')
        self.model, self.model_name, self.graph_config = model, model_name, dict(graph_config)
        self.scale, self.dtype, self.chunk_size = float(scale), dtype, chunk_size
        self.fast = FastARGCN(model, dtype, chunk_size, native) if model_name == 'argcn' else None
        self.model.to(dtype)

    @classmethod
    def from_checkpoint(cls, path, scale=1.0, dtype=torch.float32, chunk_size=256, native=None):
        model, payload = load_model(path)
        return cls(model, payload['model'], payload['config']['graph'], scale, dtype, chunk_size, native)

    def with_scale(self, scale):
        """The same model and settings for another opening scale."""
        native = self.fast.native if self.fast is not None else None
        return Predictor(self.model, self.model_name, self.graph_config, scale, self.dtype, self.chunk_size, native)

    def predict(self, opening, body, grippers, targets):
        opening, body = np.asarray(opening, np.float64), np.asarray(body, np.float64)
        grippers, targets = np.asarray(grippers, np.float64), np.asarray(targets, np.float64)
        if opening.ndim != 2 or opening.shape[1] != 3 or body.ndim != 2 or body.shape[1] != 3:
            raise ValueError(f'opening and body must be (N, 3); got {opening.shape} and {body.shape}')
        if grippers.shape != (2, 3) or targets.ndim != 3 or targets.shape[1:] != (2, 3):
            raise ValueError(f'grippers must be (2, 3) and targets (B, 2, 3); got {grippers.shape}, {targets.shape}')
        if len(targets) == 0:
            return np.zeros((0,) + opening.shape)
        centre = centre_of(body)
        normalise = lambda p: (p - centre) / self.scale  # noqa: E731
        displacement = self.predict_normalised(normalise(opening), normalise(body), normalise(grippers),
                                               normalise(targets))
        return opening[None] + displacement * self.scale

    def predict_normalised(self, opening, body, grippers, targets):
        """Body-centred, normalised inputs (the body centroid at the origin); returns displacements."""
        if self.fast is not None:
            g = self.graph_config
            oo = radius_pairs(opening, opening, g['connectivity_radius'], exclude_self=True)
            bo = radius_pairs(opening, body, g['contact_radius'])
            kept, sender = np.unique(bo[1], return_inverse=True)
            adj_bo = dense_adjacency(np.stack([bo[0], sender.reshape(-1)]), len(opening), len(kept))
            return self.fast.predict_displacement(opening, body[kept], grippers.reshape(6),
                                                  targets.reshape(-1, 6), dense_adjacency(oo, len(opening),
                                                                                          len(opening)), adj_bo)
        out = []
        with torch.no_grad():
            for start in range(0, len(targets), self.chunk_size):
                graphs = [build_graph(opening, body, grippers, t, self.graph_config)
                          for t in targets[start:start + self.chunk_size]]
                out.append(self.model(batch_to(collate_graphs(graphs), self.dtype)).to(torch.float64).numpy())
        return np.concatenate(out)
