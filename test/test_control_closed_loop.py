"""Closed loop in the simulator with the shipped ARGCN checkpoint (issue 5): the MPC inserts the jacket's
armhole (the widest opening) and the same trials with the zero-displacement model do worse, so the
learned model is what makes it work."""
import os

from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT

SCENARIO = 'jacket_hand'
SEEDS = (0, 1)


def test_the_shipped_checkpoint_exists():
    assert os.path.isfile(SHIPPED_CHECKPOINT), f'the shipped checkpoint {SHIPPED_CHECKPOINT} is missing'


def _successes(checkpoint):
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.evaluate import build_specs, run_trials
    config = load_control_config(overrides={'mpc': {'n_candidates': 64}})
    specs = build_specs([(SCENARIO, SCENARIO)], ['mpc'], len(SEEDS), seed=0, checkpoint=checkpoint, config=config,
                        record_trials=0)
    rows = run_trials(specs, workers=1, stream=open(os.devnull, 'w'))
    return sum(r['success'] for r in rows), rows


def test_shipped_checkpoint_inserts_the_jacket_and_a_useless_model_does_worse():
    with_model, rows = _successes(None)
    useless, useless_rows = _successes('zero')
    assert with_model == len(SEEDS), [(r['failure'], r['detail']) for r in rows]
    assert useless < with_model, [(r['failure'], r['steps']) for r in useless_rows]
