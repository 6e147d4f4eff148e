"""Training, checkpoints and the Predictor contract, on a tiny synthetic data set in the shard format."""
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from garment_insertion_ros.dynamics.checkpoint import CheckpointError, load_model, read_checkpoint
from garment_insertion_ros.dynamics.config import load_config, model_config
from garment_insertion_ros.dynamics.predictor import Predictor
from garment_insertion_ros.dynamics.synthetic import contact_scene, random_targets, write_synthetic_shards
from garment_insertion_ros.dynamics.training import train

pytestmark = pytest.mark.usefixtures('torch_single_thread')
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope='module')
def tiny_data(tmp_path_factory):
    directory = tmp_path_factory.mktemp('tiny')
    write_synthetic_shards(str(directory), 8, n_opening=12, n_body=48, tuples_per_shard=4, seed=3)
    return str(directory)


def _training(**overrides):
    t = dict(load_config()['training'], validation_fraction=0.0, batch_size=8, epochs=1)
    t.update(overrides)
    return t


@pytest.mark.parametrize('model_name,epochs,lr', [('argcn', 120, 3e-3), ('argcn3rel', 200, 3e-3),
                                                  ('lgdec', 120, 3e-3), ('pointnet', 120, 3e-3)])
def test_each_model_overfits_a_tiny_data_set(tiny_data, tmp_path, model_name, epochs, lr):
    out = str(tmp_path / f'{model_name}.pt')
    payload = train(model_name, [tiny_data], out, model_config(load_config(), model_name),
                    _training(epochs=epochs, learning_rate=lr, lr_decay_final=1.0), log=lambda *a: None)
    losses = [h['train_loss'] for h in payload['history']]
    assert losses[-1] < losses[0] / 10, f'{model_name}: loss {losses[0]:.3e} -> {losses[-1]:.3e}'


@pytest.fixture(scope='module')
def trained_checkpoint(tiny_data, tmp_path_factory):
    out = str(tmp_path_factory.mktemp('ckpt') / 'argcn.pt')
    payload = train('argcn', [tiny_data], out, model_config(load_config(), 'argcn'), _training(epochs=2),
                    log=lambda *a: None)
    return out, payload  # payload: what training held in memory, before any file round trip


def test_checkpoint_records_data_and_config_and_predicts_the_same_after_loading(trained_checkpoint):
    trained_checkpoint, in_memory_payload = trained_checkpoint
    payload = read_checkpoint(trained_checkpoint)
    assert [os.path.basename(d['file']) for d in payload['data']] == ['shard-00000.npz', 'shard-00001.npz']
    assert all(len(d['sha256']) == 64 and d['tuples'] == 4 for d in payload['data'])
    assert payload['config']['graph'] == load_config()['graph']
    assert payload['config']['training']['epochs'] == 2 and payload['epoch'] == 2
    from garment_insertion_ros.dynamics.models import build_model
    model = build_model('argcn', load_config()['models']['argcn'])
    model.load_state_dict(in_memory_payload['best_state_dict'])
    opening, body, grippers, rng = contact_scene(12, 48)
    targets = random_targets(grippers, 5, rng)
    in_memory = Predictor(model.eval(), 'argcn', payload['config']['graph'])
    loaded = Predictor.from_checkpoint(trained_checkpoint)
    np.testing.assert_array_equal(loaded.predict(opening, body, grippers, targets),
                                  in_memory.predict(opening, body, grippers, targets))


@pytest.mark.parametrize('model_name', ['argcn', 'pointnet'])
def test_translating_and_scaling_the_scene_moves_the_prediction_with_it(model_name):
    config = load_config()
    torch.manual_seed(1)
    from garment_insertion_ros.dynamics.models import build_model
    model = build_model(model_name, config['models'][model_name]).eval()
    predictor = Predictor(model, model_name, config['graph'], dtype=torch.float64)
    opening, body, grippers, rng = contact_scene(20, 60)
    targets = random_targets(grippers, 6, rng)
    base = predictor.predict(opening, body, grippers, targets)
    shift = np.array([3.0, -7.5, 12.25])
    moved = predictor.predict(opening + shift, body + shift, grippers + shift, targets + shift)
    np.testing.assert_allclose(moved, base + shift, atol=1e-9)
    metres = Predictor(model, model_name, config['graph'], scale=0.12, dtype=torch.float64)
    np.testing.assert_allclose(metres.predict(0.12 * opening, 0.12 * body, 0.12 * grippers, 0.12 * targets),
                               0.12 * base, atol=1e-9)
    assert np.abs(base - opening).max() > 1e-4  # a real prediction, not the input copied


def test_missing_corrupt_and_mismatched_checkpoints_raise_clear_errors(trained_checkpoint, tmp_path):
    trained_checkpoint, _ = trained_checkpoint
    with pytest.raises(CheckpointError, match='does not exist'):
        Predictor.from_checkpoint(str(tmp_path / 'nope.pt'))
    corrupt = tmp_path / 'corrupt.pt'
    corrupt.write_bytes(open(trained_checkpoint, 'rb').read()[:1000])
    with pytest.raises(CheckpointError, match='corrupt.pt: cannot be read'):
        load_model(str(corrupt))
    payload = torch.load(trained_checkpoint, weights_only=True)
    payload['config']['architecture']['latent'] = 32          # recorded config no longer fits the weights
    mismatched = tmp_path / 'mismatched.pt'
    torch.save(payload, mismatched)
    with pytest.raises(CheckpointError, match=r'expected shape \(32,'):
        load_model(str(mismatched))
    torch.save({'weights': 1}, tmp_path / 'foreign.pt')
    with pytest.raises(CheckpointError, match='format'):
        load_model(str(tmp_path / 'foreign.pt'))


def test_resume_continues_and_refuses_another_model(trained_checkpoint, tiny_data, tmp_path):
    trained_checkpoint, _ = trained_checkpoint
    out = str(tmp_path / 'resume.pt')
    open(out, 'wb').write(open(trained_checkpoint, 'rb').read())
    payload = train('argcn', [tiny_data], out, model_config(load_config(), 'argcn'), _training(epochs=3),
                    log=lambda *a: None)
    assert [h['epoch'] for h in payload['history']] == [1, 2, 3]
    assert len(payload['commands']) == 2
    with pytest.raises(CheckpointError, match='cannot resume'):
        train('lgdec', [tiny_data], out, model_config(load_config(), 'lgdec'), _training(epochs=4),
              log=lambda *a: None)


@pytest.mark.integration   # starts two training processes
def test_train_command_runs_data_parallel_with_two_processes(tiny_data, tmp_path):
    out = str(tmp_path / 'ddp.pt')
    env = dict(os.environ, OMP_NUM_THREADS='1')
    result = subprocess.run(
        [sys.executable, '-m', 'torch.distributed.run', '--nproc_per_node', '2', '--standalone',
         '-m', 'garment_insertion_ros.cli', 'train', '--model', 'argcn', '--data', tiny_data, '--out', out,
         '--epochs', '2', '--batch-size', '4', '--threads', '1'],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    payload = read_checkpoint(out)
    assert [h['processes'] for h in payload['history']] == [2, 2]
    assert result.stdout.count('validation loss') == 1  # only rank 0 reports


def test_init_starts_a_new_run_from_another_checkpoints_weights(trained_checkpoint, tiny_data, tmp_path):
    trained_checkpoint, _ = trained_checkpoint
    parent = read_checkpoint(trained_checkpoint)
    out = str(tmp_path / 'finetuned.pt')
    payload = train('argcn', [tiny_data], out, model_config(load_config(), 'argcn'), _training(epochs=1, learning_rate=0.0),
                    log=lambda *a: None, init=trained_checkpoint)
    assert [h['epoch'] for h in payload['history']] == [1]       # a new run, not a resume
    assert payload['initialised_from']['epoch'] == parent['epoch']
    assert payload['initialised_from']['data'] == parent['data']
    start = parent['best_state_dict'] or parent['state_dict']
    for name, value in payload['state_dict'].items():            # lr 0: the weights are the parent's
        assert torch.equal(value, start[name]), name
    with pytest.raises(CheckpointError, match='cannot start from it'):
        train('lgdec', [tiny_data], str(tmp_path / 'other.pt'), model_config(load_config(), 'lgdec'),
              _training(epochs=1), log=lambda *a: None, init=trained_checkpoint)
