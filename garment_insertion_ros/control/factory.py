"""Building a controller by name (kept apart from control/interface.py, which every controller imports)."""
from garment_insertion_ros.control.baselines import VisualFeedbackController
from garment_insertion_ros.control.config import load_control_config
from garment_insertion_ros.control.interface import CONTROLLER_NAMES
from garment_insertion_ros.control.mpc import MPCController


def make_controller(name, task, config=None, predictor=None):
    """Build a controller by name.

    config: the whole control config (see config/control.yaml; None loads it) - the controller reads its
    own section and the ``guard`` section. predictor: the dynamics model (``predict(opening, body,
    grippers, targets) -> (B, N_o, 3)``), needed by the two MPCs.
    """
    if config is None:
        config = load_control_config()
    if name in ('mpc', 'mpc_centroid'):
        if predictor is None:
            raise ValueError(f'controller {name!r} needs a dynamics predictor')
        cost = 'coverage' if name == 'mpc' else 'centroid'
        return MPCController(task, config, predictor, cost=cost, name=name)
    if name == 'visual_feedback':
        return VisualFeedbackController(task, config)
    raise ValueError(f'unknown controller {name!r}; choose from {", ".join(CONTROLLER_NAMES)}')
