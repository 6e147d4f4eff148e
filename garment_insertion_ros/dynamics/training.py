"""Training loop for the dynamics models: MSE on the opening displacement, validation per epoch,
resumable checkpoints, and data parallelism under torchrun (DDP, gloo on CPU).

Under ``torchrun --nproc_per_node N`` every process builds the graphs once (cheap next to training),
takes its 1/N of every epoch's shuffled training tuples, and DDP averages the gradients; validation
losses are summed across processes; only rank 0 prints and writes the checkpoint.
"""
import math
import os
import sys
import time

import numpy as np
import torch
import torch.distributed as dist

from garment_insertion_ros.dynamics.checkpoint import CheckpointError, read_checkpoint, save_checkpoint
from garment_insertion_ros.dynamics.graph_dataset import GraphDataset, collate_pairs
from garment_insertion_ros.dynamics.models import build_model
from garment_insertion_ros.dynamics.shards import file_sha256, load_tuples, shard_paths


class Distributed:
    """Rank/world size from torchrun's environment; a no-op when run as a single process."""

    def __init__(self):
        self.world_size = int(os.environ.get('WORLD_SIZE', '1'))
        self.rank = int(os.environ.get('RANK', '0'))
        if self.world_size > 1 and not dist.is_initialized():
            dist.init_process_group('gloo')

    @property
    def main(self):
        return self.rank == 0

    def sum(self, values):
        tensor = torch.tensor(values, dtype=torch.float64)
        if self.world_size > 1:
            dist.all_reduce(tensor)
        return tensor.tolist()

    def barrier(self):
        if self.world_size > 1:
            dist.barrier()

    def close(self):
        if self.world_size > 1 and dist.is_initialized():
            dist.destroy_process_group()


def split_rollouts(rollout_keys, validation_fraction, seed):
    """Indices of training and validation tuples; whole rollouts go to one side."""
    keys = np.unique(rollout_keys)
    rng = np.random.default_rng(seed)
    n_validation = int(round(len(keys) * validation_fraction)) if len(keys) > 1 else 0
    n_validation = min(max(n_validation, 1 if validation_fraction > 0 and len(keys) > 1 else 0), len(keys) - 1)
    validation_keys = set(rng.permutation(keys)[:n_validation].tolist())
    is_validation = np.array([k in validation_keys for k in rollout_keys])
    return np.flatnonzero(~is_validation), np.flatnonzero(is_validation)


def _epoch_batches(sizes, batch_size, epoch, seed, distributed, pool_batches=16):
    """This process's batches for one epoch: a seeded shuffle, then, within pools of ``pool_batches``
    batches, tuples sorted by graph size (connected body points) so that padding stays small; the
    batch order is shuffled again. Every rank gets the same number of equally sized batches."""
    rng = np.random.default_rng([seed, epoch])
    order = rng.permutation(len(sizes))
    if distributed.world_size > 1:
        per_rank = len(order) // distributed.world_size
        order = order[distributed.rank * per_rank:(distributed.rank + 1) * per_rank]
    batches = []
    pool = batch_size * pool_batches
    for start in range(0, len(order), pool):
        members = order[start:start + pool]
        members = members[np.argsort(sizes[members], kind='stable')]
        batches += [members[i:i + batch_size] for i in range(0, len(members), batch_size)]
    return [batches[i] for i in rng.permutation(len(batches))]


class ProgressLine:
    def __init__(self, enabled, stream=sys.stdout):
        self.enabled, self.stream, self.last = enabled, stream, 0.0

    def update(self, epoch, epochs, done, total, loss, started, force=False):
        now = time.time()
        if not self.enabled or (not force and now - self.last < 2.0):
            return
        self.last = now
        filled = int(20 * done / max(total, 1))
        rate = done / max(now - started, 1e-9)
        print(f'epoch {epoch}/{epochs} [{"#" * filled}{"." * (20 - filled)}] {done}/{total} tuples '
              f'loss {loss:.3e} {rate:.0f} tuples/s', file=self.stream, flush=True)


def _batches(dataset, order, batch_size):
    for start in range(0, len(order), batch_size):
        yield collate_pairs([dataset[i] for i in order[start:start + batch_size]])


def evaluate_loss(model, dataset, batch_size, distributed):
    """Mean squared error over all validation tuples (summed across processes)."""
    order = np.arange(distributed.rank, len(dataset), distributed.world_size)
    total, count = 0.0, 0
    model.eval()
    with torch.no_grad():
        for batch in _batches(dataset, order, batch_size):
            prediction = model(batch)
            total += float(((prediction - batch['target']) ** 2).sum())
            count += batch['target'].numel()
    model.train()
    total, count = distributed.sum([total, count])
    return total / count if count else float('nan')


def _same_config(saved, current):
    return {k: saved.get(k) for k in ('model', 'graph', 'architecture')} == \
           {k: current.get(k) for k in ('model', 'graph', 'architecture')}


def train(model_name, data_dirs, out, model_config, training_config, log=print, command=None, init=None):
    """Train (or resume) one model; returns the final checkpoint payload. ``init``: a checkpoint whose
    (best) weights start a new run (fine-tuning on other data); ignored when ``out`` exists (resume)."""
    distributed = Distributed()
    try:
        return _train(model_name, data_dirs, out, model_config, training_config, log, command, distributed, init)
    finally:
        distributed.close()


def _initial_weights(path, model_name, model_config):
    """(state_dict, provenance) of the checkpoint a fine-tuning run starts from."""
    saved = read_checkpoint(path)
    if not _same_config(saved['config'] | {'model': saved['model']}, dict(model_config, model=model_name)):
        raise CheckpointError(path, f'cannot start from it: it holds {saved["model"]} with graph '
                              f'{saved["config"].get("graph")} / architecture {saved["config"].get("architecture")}, '
                              f'the run asks for {model_name} with {model_config["graph"]} / {model_config["architecture"]}')
    provenance = {'path': str(path), 'sha256': file_sha256(path), 'epoch': saved['epoch'],
                  'best_validation': saved['best_validation'], 'data': saved['data'],
                  'commands': saved.get('commands', []), 'initialised_from': saved.get('initialised_from')}
    return saved.get('best_state_dict') or saved['state_dict'], provenance


def _train(model_name, data_dirs, out, model_config, training_config, log, command, distributed, init=None):
    log = log if distributed.main else (lambda *a, **k: None)
    t = dict(training_config)
    torch.manual_seed(t['seed'])
    paths = [p for d in data_dirs for p in shard_paths(d)]
    arrays, manifest = load_tuples(paths)
    if t.get('max_tuples'):
        keep = int(t['max_tuples'])
        arrays = {k: v[:keep] for k, v in arrays.items()}
    train_index, val_index = split_rollouts(arrays['rollout_key'], t['validation_fraction'], t['seed'])
    started = time.time()
    train_set = GraphDataset(arrays, model_config['graph'], train_index)
    val_set = GraphDataset(arrays, model_config['graph'], val_index)
    log(f'{len(paths)} shards, {len(train_set)} training / {len(val_set)} validation tuples; '
        f'graphs built in {time.time() - started:.1f} s')
    model = build_model(model_name, model_config['architecture'])
    optimiser = torch.optim.Adam(model.parameters(), lr=t['learning_rate'], weight_decay=t['weight_decay'])
    epochs = int(t['epochs'])
    final = t['lr_decay_final']
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimiser, lambda e: final + (1 - final) * 0.5 * (1 + math.cos(math.pi * min(e, epochs) / epochs)))
    payload = {'model': model_name, 'config': dict(model_config, training=t), 'data': manifest,
               'split': {'train': len(train_set), 'validation': len(val_set)}, 'history': [],
               'epoch': 0, 'best_validation': float('inf'), 'train_seconds': 0.0,
               'torch_version': str(torch.__version__), 'commands': []}
    if os.path.exists(out):
        saved = read_checkpoint(out)
        if not _same_config(saved['config'] | {'model': saved['model']}, dict(model_config, model=model_name)):
            raise CheckpointError(out, f'cannot resume: it holds {saved["model"]} with graph '
                                  f'{saved["config"].get("graph")} / architecture {saved["config"].get("architecture")},'
                                  f' the run asks for {model_name} with {model_config["graph"]} / '
                                  f'{model_config["architecture"]}; choose another --out')
        if [(m['sha256']) for m in saved['data']] != [m['sha256'] for m in manifest]:
            raise CheckpointError(out, f'cannot resume: it was trained on {len(saved["data"])} shards '
                                  f'({sum(m["tuples"] for m in saved["data"])} tuples), the data given now has '
                                  f'{len(manifest)} shards ({sum(m["tuples"] for m in manifest)} tuples) or '
                                  'different contents; choose another --out')
        model.load_state_dict(saved['state_dict'])
        optimiser.load_state_dict(saved['optimizer'])
        schedule.load_state_dict(saved['scheduler'])
        payload.update({k: saved[k] for k in ('history', 'epoch', 'best_validation', 'train_seconds', 'commands')})
        if saved.get('initialised_from'):
            payload['initialised_from'] = saved['initialised_from']
        payload['best_state_dict'] = saved.get('best_state_dict')
        payload['config']['training'] = dict(saved['config']['training'], epochs=epochs)
        log(f'resuming {out} after epoch {saved["epoch"]}')
    elif init:
        state, payload['initialised_from'] = _initial_weights(init, model_name, model_config)
        model.load_state_dict(state)
        log(f'starting from the weights of {init} (epoch {payload["initialised_from"]["epoch"]})')
    payload['commands'] = list(payload['commands']) + [command or ' '.join(sys.argv)]
    network = model
    if distributed.world_size > 1:
        network = torch.nn.parallel.DistributedDataParallel(model)
    progress = ProgressLine(distributed.main)
    batch_size = int(t['batch_size'])
    sizes = np.array([len(graph.body) for graph in train_set.graphs])
    for epoch in range(payload['epoch'] + 1, epochs + 1):
        epoch_start = time.time()
        running, seen = 0.0, 0
        network.train()
        for members in _epoch_batches(sizes, batch_size, epoch, t['seed'], distributed):
            batch = collate_pairs([train_set[i] for i in members])
            optimiser.zero_grad(set_to_none=True)
            loss = torch.nn.functional.mse_loss(network(batch), batch['target'])
            loss.backward()
            if t.get('grad_clip'):
                torch.nn.utils.clip_grad_norm_(model.parameters(), t['grad_clip'])
            optimiser.step()
            seen += len(batch['target'])
            running += float(loss.detach()) * len(batch['target'])
            progress.update(epoch, epochs, seen * distributed.world_size, len(train_set), running / seen,
                            epoch_start)
        schedule.step()
        train_loss = distributed.sum([running, seen])
        train_loss = train_loss[0] / max(train_loss[1], 1)
        val_loss = evaluate_loss(model, val_set, batch_size, distributed) if len(val_set) else train_loss
        seconds = time.time() - epoch_start
        payload['train_seconds'] += seconds
        improved = val_loss < payload['best_validation']
        if improved or payload.get('best_state_dict') is None:
            payload['best_validation'] = val_loss
            payload['best_state_dict'] = {k: v.detach().clone() for k, v in model.state_dict().items()}
        payload['history'].append({'epoch': epoch, 'train_loss': train_loss, 'validation_loss': val_loss,
                                   'processes': distributed.world_size,
                                   'seconds': seconds, 'lr': optimiser.param_groups[0]['lr']})
        payload.update(epoch=epoch, state_dict=model.state_dict(), optimizer=optimiser.state_dict(),
                       scheduler=schedule.state_dict())
        log(f'epoch {epoch}/{epochs} train {train_loss:.4e} validation {val_loss:.4e}'
            f'{" (best)" if improved else ""} {seconds:.1f} s')
        if distributed.main:
            save_checkpoint(out, payload)
        distributed.barrier()
    return payload
