"""Closed loop in the simulator with the shipped ARGCN checkpoint (issue 5): the MPC inserts the jacket's
armhole (the widest opening) and the same trials with the zero-displacement model do worse, so the
learned model is what makes it work."""
import os

import pytest

from garment_insertion_ros.control.predictors import SHIPPED_CHECKPOINT

SCENARIO = 'jacket_hand'
SEEDS = (0, 1)


def test_the_shipped_checkpoint_exists():
    assert os.path.isfile(SHIPPED_CHECKPOINT), f'the shipped checkpoint {SHIPPED_CHECKPOINT} is missing'


@pytest.mark.integration   # whole simulated episodes
def test_shipped_checkpoint_inserts_the_jacket_and_a_useless_model_does_worse(tmp_path):
    """Both models in one evaluation (as ``evaluate-control --checkpoint A B``): the same trials for
    each, rows and table lines named after the checkpoints."""
    from garment_insertion_ros.control.config import load_control_config
    from garment_insertion_ros.control.evaluate import evaluate
    config = load_control_config(overrides={'mpc': {'n_candidates': 64}})
    rows, summary, _ = evaluate([(SCENARIO, SCENARIO)], ['mpc'], len(SEEDS), seed=0, checkpoint=[None, 'zero'],
                                config=config, workers=1, out_dir=str(tmp_path), stream=open(os.devnull, 'w'))
    by_model = {label: [r for r in rows if r['controller'] == label] for label in ('mpc (shipped)', 'mpc (zero)')}
    assert [r['seed'] for r in by_model['mpc (shipped)']] == [r['seed'] for r in by_model['mpc (zero)']]
    with_model = sum(r['success'] for r in by_model['mpc (shipped)'])
    useless = sum(r['success'] for r in by_model['mpc (zero)'])
    assert with_model == len(SEEDS), [(r['failure'], r['detail']) for r in by_model['mpc (shipped)']]
    assert useless < with_model, [(r['failure'], r['steps']) for r in by_model['mpc (zero)']]
    assert {row['controller'] for row in summary} == set(by_model)
    table = (tmp_path / 'results.md').read_text()
    assert '| mpc (shipped) |' in table and '| mpc (zero) |' in table and 'zero-displacement ablation' in table
