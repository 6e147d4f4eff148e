"""Graphs built once per tuple ahead of training, and the padded batches the models consume.

A batch is a dict of tensors: opening (B, N_o, 3), body (B, M, 3) padded to the largest M in the batch
with body_mask (B, M), body_all (B, N_b, 3) with body_all_mask, grippers_before/after (B, 2, 3), dense
0/1 adjacencies adj_oo (B, N_o, N_o), adj_bo (B, N_o, M), adj_go (B, N_o, 2), and, for training, the
target displacement (B, N_o, 3). Dense masks let every relation be aggregated with batched matmuls.
"""
import numpy as np
import torch

from garment_insertion_ros.dynamics.graph import build_graph, dense_adjacency


class GraphDataset(torch.utils.data.Dataset):
    def __init__(self, arrays, graph_config, indices=None):
        indices = range(len(arrays['opening_before'])) if indices is None else indices
        self.graphs, self.targets = [], []
        for i in indices:
            self.graphs.append(build_graph(arrays['opening_before'][i], arrays['body_points'][i],
                                           arrays['grippers_before'][i], arrays['grippers_after'][i],
                                           graph_config))
            self.targets.append((arrays['opening_after'][i] - arrays['opening_before'][i]).astype(np.float32))

    def __len__(self):
        return len(self.graphs)

    def __getitem__(self, index):
        return self.graphs[index], self.targets[index]


def _pad(arrays, length):
    out = np.zeros((len(arrays), length) + arrays[0].shape[1:], np.float32)
    mask = np.zeros((len(arrays), length), np.float32)
    for i, a in enumerate(arrays):
        out[i, :len(a)] = a
        mask[i, :len(a)] = 1.0
    return out, mask


def collate_graphs(graphs, targets=None):
    """Pad a list of SampleGraph (and optional target displacements) into one batch dict."""
    n_opening = {len(g.opening) for g in graphs}
    if len(n_opening) != 1:
        raise ValueError(f'all graphs in a batch need the same number of opening points, got {n_opening}')
    n_o = n_opening.pop()
    m = max(1, max(len(g.body) for g in graphs))  # at least one (masked) column keeps shapes valid
    body, body_mask = _pad([g.body for g in graphs], m)
    body_all, body_all_mask = _pad([g.body_all for g in graphs], max(len(g.body_all) for g in graphs))
    batch = {
        'opening': np.stack([g.opening for g in graphs]),
        'body': body, 'body_mask': body_mask, 'body_all': body_all, 'body_all_mask': body_all_mask,
        'grippers_before': np.stack([g.grippers_before for g in graphs]),
        'grippers_after': np.stack([g.grippers_after for g in graphs]),
        'adj_oo': np.stack([dense_adjacency(g.oo_edges, n_o, n_o) for g in graphs]),
        'adj_bo': np.stack([dense_adjacency(g.bo_edges, n_o, m) for g in graphs]),
        'adj_go': np.stack([dense_adjacency(g.go_edges, n_o, 2) for g in graphs]),
    }
    if targets is not None:
        batch['target'] = np.stack(targets)
    return {key: torch.from_numpy(np.ascontiguousarray(value)) for key, value in batch.items()}


def collate_pairs(items):
    graphs, targets = zip(*items)
    return collate_graphs(list(graphs), list(targets))


def batch_to(batch, dtype):
    return {key: value.to(dtype) for key, value in batch.items()}
