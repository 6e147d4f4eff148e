"""The straightforward implementation of eqs. 1-4: one node list, one edge list per relation, every
quantity computed per edge exactly as written (per-head W^k_r, the concatenation [W h_i || W h_j],
W_b_r applied to every edge's concatenated heads, then summed). Nothing is dropped or fused.

It is the yardstick the fast path (fast.py) and the training module (argcn.py) are tested against in
fp64, and the "reference" row of ``bench dynamics``. It uses the parameters of an ``ARGCN`` module.
"""
import copy

import numpy as np
import torch

from garment_insertion_ros.dynamics.attention import edge_attention_weights
from garment_insertion_ros.dynamics.graph import centre_of, radius_pairs


def literal_forward(model, features, edges, n_nodes):
    """features (n_nodes, F); edges: list per relation of (receivers (E,), senders (E,)) node indices.

    Returns the decoded displacement of every node (callers keep the opening rows).
    """
    h = model.encoder(features)
    for layer in model.layers:
        k_heads, d_k = layer.heads, layer.head_dim
        out = h @ layer.w_self                                            # W_0 h_i
        for r, (receivers, senders) in enumerate(edges):
            head_outputs = []
            for k in range(k_heads):
                w_rk = layer.w_relation[r][:, k * d_k:(k + 1) * d_k]      # W^k_r
                wh_i, wh_j = h[receivers] @ w_rk, h[senders] @ w_rk
                scores = torch.relu(torch.cat([wh_i, wh_j], dim=1) @ layer.alpha[r, k])   # eq. 4 numerator
                a = edge_attention_weights(scores[:, None], receivers, n_nodes, layer.epsilon)
                head_outputs.append(a * wh_j)                             # eq. 3
            x_ij = torch.cat(head_outputs, dim=1) @ layer.w_heads[r]      # eq. 2, per edge
            out = out.index_add(0, receivers, x_ij)                       # eq. 1 sums
        h = torch.relu(out)
    return model.decoder(h)


def reference_predict(model, opening, body, grippers, targets, graph_config, dtype=torch.float64):
    """B candidate actions sharing one state, as B separate copies of the full graph (ARGCN only).

    Inputs in normalised units, world frame; returns (B, N_o, 3) predicted opening positions.
    """
    if model.action_as_relation:
        raise ValueError('reference_predict implements the 2-relation ARGCN')
    centre = centre_of(body)
    opening_c = np.asarray(opening, np.float64) - centre
    body_c = np.asarray(body, np.float64) - centre
    before = np.asarray(grippers, np.float64).reshape(6) - np.tile(centre, 2)
    after = np.asarray(targets, np.float64).reshape(-1, 6) - np.tile(centre, 2)
    n_o, n_b, n_candidates = len(opening_c), len(body_c), len(after)
    n = n_o + n_b
    oo = radius_pairs(opening_c, opening_c, graph_config['connectivity_radius'], exclude_self=True)
    bo = radius_pairs(opening_c, body_c, graph_config['contact_radius'])
    bo = np.stack([bo[0], bo[1] + n_o])                                   # body nodes follow opening nodes
    positions = np.concatenate([opening_c, body_c])
    is_body = np.concatenate([np.zeros(n_o), np.ones(n_b)])[:, None]
    features = np.concatenate([
        np.broadcast_to(positions, (n_candidates, n, 3)),
        np.broadcast_to(before, (n_candidates, n, 6)),
        np.broadcast_to(after[:, None, :], (n_candidates, n, 6)),
        np.broadcast_to(is_body, (n_candidates, n, 1))], axis=2).reshape(-1, 16)
    offsets = (np.arange(n_candidates) * n)[:, None]

    def replicate(pairs):  # the same edges in every candidate's copy of the graph
        return tuple(torch.from_numpy((pairs[i][None, :] + offsets).reshape(-1)) for i in (0, 1))
    model = copy.deepcopy(model).to(dtype)  # leave the caller's module in its dtype
    with torch.no_grad():
        out = literal_forward(model, torch.from_numpy(features).to(dtype), [replicate(oo), replicate(bo)],
                              n_candidates * n)
    displacement = out.reshape(n_candidates, n, 3)[:, :n_o].numpy()
    return np.asarray(opening, np.float64)[None] + displacement
