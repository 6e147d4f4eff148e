"""Sec. VII-A evaluation: per-point prediction error of each model on each test set (Fig. 5).

The error of one opening point in one tuple is || predicted - true || (Euclidean, after the action),
in opening-radius units; millimetres are the same numbers times the stated real opening radius.
Every tuple is predicted through the same batched forward pass used in training (exactly equal to the
literal eqs. 1-4, see the tests), with each tuple's own state and action.
"""
import json
import os
from collections import Counter

import numpy as np
import torch

from garment_insertion_ros.dynamics.checkpoint import load_model
from garment_insertion_ros.dynamics.graph_dataset import GraphDataset, collate_pairs
from garment_insertion_ros.dynamics.models import DISPLAY_NAMES
from garment_insertion_ros.dynamics.shards import file_sha256, load_tuples, shard_paths

STATIC = 'static'  # reference row: predict that the opening does not move


def point_errors(model, graph_config, arrays, batch_size=64):
    """(T * N_o,) per-point errors in opening-radius units; ``model=None`` is the static prediction."""
    if model is None:
        return np.linalg.norm(arrays['opening_after'] - arrays['opening_before'], axis=-1).reshape(-1)
    dataset = GraphDataset(arrays, graph_config)
    errors = []
    with torch.no_grad():
        for start in range(0, len(dataset), batch_size):
            batch = collate_pairs([dataset[i] for i in range(start, min(start + batch_size, len(dataset)))])
            residual = model(batch) - batch['target']
            errors.append(torch.linalg.norm(residual, dim=-1).reshape(-1).numpy())
    return np.concatenate(errors).astype(np.float64)


def summarise(errors, scale_m):
    mm = 1000.0 * scale_m
    return {'points': int(errors.size), 'mean': float(errors.mean()), 'median': float(np.median(errors)),
            'p90': float(np.percentile(errors, 90)), 'mean_mm': float(errors.mean() * mm),
            'median_mm': float(np.median(errors) * mm), 'p90_mm': float(np.percentile(errors, 90) * mm)}


def _by_body_kind(errors, body_kind, names, scale_m):
    per_tuple = errors.reshape(len(body_kind), -1)
    out = {}
    for code in np.unique(body_kind):
        name = names[code] if names and 0 <= code < len(names) else str(int(code))
        out[name] = summarise(per_tuple[body_kind == code].reshape(-1), scale_m)
    return out


def model_labels(models):
    """The table's name of each (label, path, ...) entry: the model's display name, with the checkpoint's
    file name added where two checkpoints of one kind are compared (else their rows and plots merge)."""
    kinds = [entry[0] for entry in models]
    labels = [f'{kind} ({os.path.splitext(os.path.basename(entry[1]))[0]})' if kinds.count(kind) > 1 else kind
              for kind, entry in zip(kinds, models)]
    counts, seen = Counter(labels), Counter()
    numbered = []
    for label in labels:                      # the same file name twice (other folders): number them
        seen[label] += 1
        numbered.append(f'{label} #{seen[label]}' if counts[label] > 1 else label)
    return numbered


def evaluate(data_dirs, checkpoints, scale_m, include_static=True):
    """Returns (results dict for JSON, {(dataset, model label): errors})."""
    models = []
    for path in checkpoints:
        model, payload = load_model(path)
        payload = {'config': payload['config'], 'model': payload['model'], 'epoch': payload.get('epoch'),
                   'sha256': file_sha256(path)}
        models.append((DISPLAY_NAMES.get(payload['model'], payload['model']), path, model, payload))
    models = [(label, *rest) for label, rest in zip(model_labels(models), (m[1:] for m in models))]
    rows, errors_by_key, datasets = [], {}, []
    for directory in data_dirs:
        paths = shard_paths(directory)
        arrays, manifest = load_tuples(paths)
        name = os.path.basename(os.path.normpath(directory))
        datasets.append({'name': name, 'path': os.path.abspath(directory), 'tuples': len(arrays['opening_before']),
                         'shards': manifest})
        entries = list(models) + ([(STATIC, None, None, None)] if include_static else [])
        for label, path, model, payload in entries:
            errors = point_errors(model, payload and payload['config']['graph'], arrays)
            errors_by_key[(name, label)] = errors
            by_kind = _by_body_kind(errors, arrays['body_kind'], manifest[0].get('body_kinds'), scale_m)
            rows.append(dict(summarise(errors, scale_m), dataset=name, model=label, by_body_kind=by_kind,
                             checkpoint=os.path.abspath(path) if path else None,
                             checkpoint_sha256=payload and payload['sha256'],
                             checkpoint_epoch=payload and payload['epoch']))
    return {'scale_m': scale_m, 'datasets': datasets, 'rows': rows}, errors_by_key


def markdown_table(results):
    mm = f'mm at R = {results["scale_m"]} m'
    lines = [f'| test set | model | mean (R) | median (R) | p90 (R) | mean ({mm}) | median (mm) | p90 (mm) |',
             '|---|---|---|---|---|---|---|---|']
    for r in results['rows']:
        lines.append(f'| {r["dataset"]} | {r["model"]} | {r["mean"]:.4f} | {r["median"]:.4f} | {r["p90"]:.4f} | '
                     f'{r["mean_mm"]:.1f} | {r["median_mm"]:.1f} | {r["p90_mm"]:.1f} |')
    return '\n'.join(lines) + '\n'


def box_plot(errors_by_key, scale_m, path):
    """Fig. 5 style: one group of boxes per test set, one box per model (static reference left out)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    datasets = list(dict.fromkeys(d for d, _ in errors_by_key))
    labels = list(dict.fromkeys(m for _, m in errors_by_key if m != STATIC))
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(datasets) * len(labels) / 2, 4))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    width = 0.8 / max(len(labels), 1)
    for i, label in enumerate(labels):
        data = [errors_by_key[(d, label)] * 1000.0 * scale_m for d in datasets]
        positions = [j + (i - (len(labels) - 1) / 2) * width for j in range(len(datasets))]
        parts = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True, showfliers=False)
        for box in parts['boxes']:
            box.set_facecolor(colours[i % len(colours)])
        ax.plot([], [], 's', color=colours[i % len(colours)], label=label)
    ax.set_xticks(range(len(datasets)))
    ax.set_xticklabels(datasets)
    ax.set_ylabel(f'per-point error (mm, opening radius {scale_m} m)')
    ax.legend(loc='upper left', fontsize='small')
    ax.grid(axis='y', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_json(results, path):
    with open(path, 'w') as f:
        json.dump(results, f, indent=2)
