"""The shipped ARGCN checkpoint reproduces its committed evaluation numbers on the committed test shard.

Regenerate the expected numbers after replacing the checkpoint (see results/dynamics/README.md):
    garment-insertion evaluate-model --data garment_insertion_ros/data/test_shards \\
        --models garment_insertion_ros/data/checkpoints/argcn.pt --no-static \\
        --json garment_insertion_ros/data/test_shards/expected_argcn.json
"""
import json
import os
import shutil

import pytest

from garment_insertion_ros.dynamics.evaluation import evaluate, model_labels
from garment_insertion_ros.dynamics.predictor import Predictor
from garment_insertion_ros.dynamics.shards import file_sha256, load_shard

pytestmark = pytest.mark.usefixtures('torch_single_thread')
PACKAGE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'garment_insertion_ros')
CHECKPOINT = os.path.join(PACKAGE, 'data', 'checkpoints', 'argcn.pt')
SHARDS = os.path.join(PACKAGE, 'data', 'test_shards')
EXPECTED = os.path.join(SHARDS, 'expected_argcn.json')


def test_shipped_checkpoint_reproduces_the_committed_numbers():
    expected = json.load(open(EXPECTED))
    (row,) = expected['rows']
    assert file_sha256(CHECKPOINT) == row['checkpoint_sha256'], \
        'argcn.pt changed since expected_argcn.json was written: regenerate it (see this module\'s docstring)'
    results, _ = evaluate([SHARDS], [CHECKPOINT], expected['scale_m'], include_static=False)
    (found,) = results['rows']
    for key in ('points', 'mean', 'median', 'p90', 'mean_mm', 'median_mm', 'p90_mm'):
        assert found[key] == pytest.approx(row[key], rel=1e-4), key


def test_shipped_checkpoint_beats_the_no_motion_prediction_on_the_test_shard():
    shard = load_shard(os.path.join(SHARDS, 'shard-00000.npz'))
    predictor = Predictor.from_checkpoint(CHECKPOINT)
    static, model = 0.0, 0.0
    for i in range(len(shard['opening_before'])):
        prediction = predictor.predict(shard['opening_before'][i], shard['body_points'][i],
                                       shard['grippers_before'][i], shard['grippers_after'][i][None])[0]
        model += ((prediction - shard['opening_after'][i]) ** 2).sum()
        static += ((shard['opening_before'][i] - shard['opening_after'][i]) ** 2).sum()
    assert model < 0.8 * static


def test_two_checkpoints_of_one_kind_get_rows_of_their_own(tmp_path):
    copy = tmp_path / 'argcn_copy.pt'
    shutil.copy(CHECKPOINT, copy)
    results, errors = evaluate([SHARDS], [CHECKPOINT, str(copy)], 0.1, include_static=False)
    assert [row['model'] for row in results['rows']] == ['ARGCN (argcn)', 'ARGCN (argcn_copy)']
    assert len(errors) == 2
    assert results['rows'][0]['mean'] == pytest.approx(results['rows'][1]['mean'])


def test_model_labels_stay_plain_when_the_kinds_differ_and_are_numbered_for_one_file_name_twice():
    assert model_labels([('ARGCN', 'a/argcn.pt'), ('PointNet', 'b/p.pt')]) == ['ARGCN', 'PointNet']
    assert model_labels([('ARGCN', 'a/argcn.pt'), ('ARGCN', 'b/argcn.pt')]) == ['ARGCN (argcn) #1', 'ARGCN (argcn) #2']
