"""Checkpoint files: what is saved, and clear errors for missing, corrupt or mismatched ones.

A checkpoint is a torch.save'd dict of plain types and tensors (loadable with weights_only=True):
format, model name, config (graph radii + architecture + training), state_dict (and best_state_dict,
the weights with the lowest validation loss, used for prediction), optimizer state, epoch, history,
the data manifest (file, sha256, tuple count of every shard) and the environment (torch version).
"""
import os

import torch

from garment_insertion_ros.dynamics.models import MODEL_NAMES, build_model

FORMAT = 'garment_insertion_ros.dynamics/1'


class CheckpointError(Exception):
    def __init__(self, path, reason):
        super().__init__(f'checkpoint {path}: {reason}')
        self.path, self.reason = path, reason


def save_checkpoint(path, payload):
    """Atomic write (a crash mid-save never leaves a half-written checkpoint at ``path``)."""
    payload = dict(payload, format=FORMAT)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f'{path}.tmp{os.getpid()}'
    torch.save(payload, tmp)
    os.replace(tmp, path)


def read_checkpoint(path):
    if not os.path.exists(path):
        raise CheckpointError(path, 'file does not exist')
    try:
        payload = torch.load(path, map_location='cpu', weights_only=True)
    except Exception as exc:  # truncated zip, not a torch file, pickle of disallowed types
        detail = ' '.join(str(exc).split())
        detail = detail if len(detail) < 400 else detail[:200] + ' ... ' + detail[-180:]
        raise CheckpointError(path, f'cannot be read as a torch checkpoint ({type(exc).__name__}: {detail})') from exc
    if not isinstance(payload, dict) or payload.get('format') != FORMAT:
        found = payload.get('format') if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(path, f'format {found!r}, expected {FORMAT!r}')
    for key in ('model', 'config', 'state_dict'):
        if key not in payload:
            raise CheckpointError(path, f'missing entry {key!r}')
    if payload['model'] not in MODEL_NAMES:
        raise CheckpointError(path, f'model {payload["model"]!r} is not one of {MODEL_NAMES}')
    return payload


def check_state_dict(path, model, state_dict):
    """Compare names and shapes before loading, to report every mismatch at once."""
    expected = {name: tuple(t.shape) for name, t in model.state_dict().items()}
    found = {name: tuple(t.shape) for name, t in state_dict.items()}
    problems = [f'missing {n} (expected {s})' for n, s in expected.items() if n not in found]
    problems += [f'unexpected {n} {s}' for n, s in found.items() if n not in expected]
    problems += [f'{n}: expected shape {expected[n]}, found {found[n]}'
                 for n in expected if n in found and expected[n] != found[n]]
    if problems:
        raise CheckpointError(path, 'weights do not match the recorded architecture: ' + '; '.join(problems[:8])
                              + (f' (+{len(problems) - 8} more)' if len(problems) > 8 else ''))


def load_model(path, which='best'):
    """(model in eval mode, payload). ``which``: 'best' (lowest validation loss) or 'last'."""
    payload = read_checkpoint(path)
    config = payload['config']
    try:
        model = build_model(payload['model'], config['architecture'])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(path, f'architecture {config.get("architecture")!r} cannot build '
                              f'{payload["model"]}: {exc}') from exc
    state = payload.get('best_state_dict') if which == 'best' else None
    state = state or payload['state_dict']
    check_state_dict(path, model, state)
    model.load_state_dict(state)
    model.eval()
    return model, payload
