"""Dynamics models for the controllers: the shipped/trained ARGCN checkpoint, an untrained ARGCN (only for
timing), and the deliberately useless zero-displacement model (an ablation showing the model matters)."""
import os

import numpy as np

SHIPPED_CHECKPOINT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                  'data', 'checkpoints', 'argcn.pt')


class ZeroDisplacementPredictor:
    """Predicts that the opening does not move, whatever the action: every candidate costs the same."""

    def predict(self, opening, body, grippers, targets):
        return np.repeat(np.asarray(opening, dtype=np.float64)[None], len(targets), axis=0)


def untrained_argcn_predictor(seed=0):
    """ARGCN with the configured architecture and random weights (for timing before a checkpoint exists)."""
    import torch

    from garment_insertion_ros.dynamics.config import load_config
    from garment_insertion_ros.dynamics.models import build_model
    from garment_insertion_ros.dynamics.predictor import Predictor

    config = load_config()
    torch.manual_seed(seed)
    model = build_model('argcn', config['models']['argcn']).eval()
    return Predictor(model, 'argcn', config['graph'])


def load_predictor(checkpoint):
    """'zero' -> ZeroDisplacementPredictor; a path (or None for the shipped one) -> Predictor."""
    if checkpoint == 'zero':
        return ZeroDisplacementPredictor()
    from garment_insertion_ros.dynamics.predictor import Predictor
    return Predictor.from_checkpoint(checkpoint or SHIPPED_CHECKPOINT)
