"""Sec. IV-B: the Attention-based Relational GCN (eqs. 1-4) and its 3-relation variant (ARGCN-3REL).

Per layer (separate weights per layer), for every receiver i:

    h'_i = ReLU( sum_r sum_{j in N_i^r} x_ij,r + W_0 h_i )                                    (1)
    x_ij,r = W_b_r [x^1_ij,r || ... || x^K_ij,r]                                              (2)
    x^k_ij,r = a^k_ij,r W^k_r h_j                                                             (3)
    a^k_ij,r = ReLU(alpha_k,r^T [W^k_r h_i || W^k_r h_j]) / sum_m (same)  (see attention.py)  (4)

Only opening nodes receive edges; body (and gripper) nodes only send, so their update reduces to
ReLU(W_0 h). Because W_b_r is linear and the weights sum over j, sum_j W_b_r[...] = W_b_r sum_j [...]:
this module applies W_b_r once per receiver after aggregation (exact; the literal per-edge form is in
reference.py and the tests compare the two in fp64). Row-vector convention: h @ W.

Node features (ARGCN): [position (3), grippers before (6), grippers after (6), is_body (1)], i.e. the
action concatenated to every node as in Sec. IV-A. ARGCN-3REL: [position (3), one-hot node type
(opening, body, gripper) (3)], with two gripper nodes at the post-action gripper positions that send
``go`` edges (the geometric action encoding) instead of the concatenated action.
The decoder outputs each opening point's displacement; the prediction is current position + displacement.
"""
import math

import torch
from torch import nn

from garment_insertion_ros.dynamics.attention import attention_aggregate


def _normal(shape, std):
    return nn.Parameter(torch.randn(shape) * std)


class AttentionRelationalLayer(nn.Module):
    """One ARGCN layer for R relations whose receivers are the opening nodes (dense masked form)."""

    def __init__(self, latent, heads, relations, epsilon):
        super().__init__()
        if latent % heads:
            raise ValueError(f'latent size {latent} is not divisible by {heads} heads')
        self.latent, self.heads, self.head_dim, self.epsilon = latent, heads, latent // heads, epsilon
        gain = math.sqrt(2.0 / latent / (relations + 1))  # He init shared by self term and R messages
        self.w_self = _normal((latent, latent), gain)                                   # W_0
        self.w_relation = _normal((relations, latent, latent), 1.0 / math.sqrt(latent))  # [W^1_r..W^K_r]
        self.alpha = _normal((relations, heads, 2 * self.head_dim), 1.0 / math.sqrt(2 * self.head_dim))
        self.w_heads = _normal((relations, latent, latent), gain)                        # W_b_r

    def score_projections(self, r):
        """(D, K) each: alpha^T [W^k h_i || W^k h_j] = h_i . P_recv[:, k] + h_j . P_send[:, k]."""
        w = self.w_relation[r].view(self.latent, self.heads, self.head_dim)
        d_k = self.head_dim
        return (torch.einsum('dkj,kj->dk', w, self.alpha[r, :, :d_k]),
                torch.einsum('dkj,kj->dk', w, self.alpha[r, :, d_k:]))

    def relation_message(self, r, h_receivers, h_senders, adjacency):
        """sum_j x_ij,r for every receiver: (B, N, D)."""
        batch, n_recv, _ = h_receivers.shape
        project_receiver, project_sender = self.score_projections(r)
        receiver_term = (h_receivers @ project_receiver).transpose(1, 2)              # (B, K, N)
        sender_term = (h_senders @ project_sender).transpose(1, 2)                    # (B, K, S)
        values = (h_senders @ self.w_relation[r]).view(batch, -1, self.heads, self.head_dim).transpose(1, 2)
        aggregated = attention_aggregate(receiver_term, sender_term, values, adjacency, self.epsilon)
        return aggregated.transpose(1, 2).reshape(batch, n_recv, -1) @ self.w_heads[r]

    def forward(self, h_opening, sender_sets, relation_inputs):
        """relation_inputs: per relation (index of the sender set, adjacency (B, N_o, S))."""
        out = h_opening @ self.w_self
        for r, (sender_index, adjacency) in enumerate(relation_inputs):
            h_senders = h_opening if sender_index is None else sender_sets[sender_index]
            out = out + self.relation_message(r, h_opening, h_senders, adjacency)
        return torch.relu(out), [torch.relu(h @ self.w_self) for h in sender_sets]


class ARGCN(nn.Module):
    """ARGCN (action in node features, relations oo and bo) or ARGCN-3REL (action_as_relation)."""

    def __init__(self, latent=64, layers=8, heads=4, attention_epsilon=1e-3, action_as_relation=False):
        super().__init__()
        self.action_as_relation = action_as_relation
        self.n_features = 6 if action_as_relation else 16
        relations = 3 if action_as_relation else 2
        self.encoder = nn.Linear(self.n_features, latent)
        self.layers = nn.ModuleList(AttentionRelationalLayer(latent, heads, relations, attention_epsilon)
                                    for _ in range(layers))
        self.decoder = nn.Linear(latent, 3)

    def node_features(self, batch):
        return typed_node_features(batch) if self.action_as_relation else action_node_features(batch)

    def relation_inputs(self, batch):
        return relation_inputs(batch, self.action_as_relation)

    def forward(self, batch):
        x_opening, sender_features = self.node_features(batch)
        h_opening = self.encoder(x_opening)
        sender_sets = [self.encoder(x) for x in sender_features]
        relations = self.relation_inputs(batch)
        for layer in self.layers:
            h_opening, sender_sets = layer(h_opening, sender_sets, relations)
        return self.decoder(h_opening)


def typed_node_features(batch):
    """[position, one-hot type (opening, body, gripper)] for opening, body and post-action grippers."""
    def typed(points, kind):
        flag = torch.zeros(points.shape[:-1] + (3,), dtype=points.dtype)
        flag[..., kind] = 1.0
        return torch.cat([points, flag], dim=-1)
    return typed(batch['opening'], 0), [typed(batch['body'], 1), typed(batch['grippers_after'], 2)]


def action_node_features(batch):
    """[position, grippers before, grippers after, is_body] for opening and body nodes."""
    opening = batch['opening']
    batch_size = opening.shape[0]
    action = torch.cat([batch['grippers_before'].reshape(batch_size, 6),
                        batch['grippers_after'].reshape(batch_size, 6)], dim=-1)

    def with_action(points, is_body):
        n = points.shape[1]
        flag = torch.full((batch_size, n, 1), float(is_body), dtype=points.dtype)
        return torch.cat([points, action[:, None, :].expand(batch_size, n, 12), flag], dim=-1)
    return with_action(opening, 0), [with_action(batch['body'], 1)]


def relation_inputs(batch, with_action_relation):
    """(sender set index or None for opening->opening, adjacency) per relation, in parameter order."""
    relations = [(None, batch['adj_oo']), (0, batch['adj_bo'])]
    if with_action_relation:
        relations.append((1, batch['adj_go']))
    return relations
