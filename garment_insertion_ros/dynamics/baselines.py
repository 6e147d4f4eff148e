"""Sec. VII-A baselines other than ARGCN-3REL (which is ``ARGCN(action_as_relation=True)``).

LG-DEC-style relational GCN (the original code of [43] is not public; this is what we implemented):
  same graph, node features, linear encoder/decoder, depth and width as ARGCN-3REL (relations oo, bo and
  the geometric action relation go, gripper nodes at the post-action positions), but no attention:
      h'_i = ReLU( W_0 h_i + sum_r (1/|N_i^r|) sum_{j in N_i^r} (W_r h_j + U_r (p_j - p_i)) )
  i.e. relation-specific mean aggregation (fixed normalisation 1/|N_i^r|, zero for an empty
  neighbourhood) of messages built from the sender's state and the relative position p_j - p_i of the
  two points (an edge feature, as in graph dynamics models for deformables with contacts). Sender-only
  nodes update with ReLU(W_0 h).

Two-branch segmentation PointNet [53]: a shared per-point MLP for the opening and another for the body
cloud (all body points), each max-pooled to a global feature; the two global features and the action
(grippers before and after, 12 numbers) are concatenated and appended to every opening point's local
feature; a per-point MLP head outputs the displacement.
"""
import math

import torch
from torch import nn

from garment_insertion_ros.dynamics.argcn import relation_inputs, typed_node_features


class RelationalMeanLayer(nn.Module):
    def __init__(self, latent, relations):
        super().__init__()
        gain = math.sqrt(2.0 / latent / (relations + 1))
        self.w_self = nn.Parameter(torch.randn(latent, latent) * gain)
        self.w_relation = nn.Parameter(torch.randn(relations, latent, latent) * gain)
        self.w_offset = nn.Parameter(torch.randn(relations, 3, latent) * gain)

    def forward(self, h_opening, p_opening, senders, relation_inputs):
        """senders: list of (h, p) per sender set; relation_inputs: (sender index or None, adjacency)."""
        out = h_opening @ self.w_self
        for r, (sender_index, adjacency) in enumerate(relation_inputs):
            h_send, p_send = (h_opening, p_opening) if sender_index is None else senders[sender_index]
            degree = adjacency.sum(-1, keepdim=True)
            mean = adjacency / degree.clamp_min(1.0)
            sender_message = h_send @ self.w_relation[r] + p_send @ self.w_offset[r]
            # (1/|N|) sum_j U_r (p_j - p_i) = mean_j(U_r p_j) - [|N| > 0] U_r p_i
            receiver_offset = (degree > 0).to(p_opening.dtype) * (p_opening @ self.w_offset[r])
            out = out + mean @ sender_message - receiver_offset
        return torch.relu(out), [(torch.relu(h @ self.w_self), p) for h, p in senders]


class LGDEC(nn.Module):
    def __init__(self, latent=64, layers=8):
        super().__init__()
        self.encoder = nn.Linear(6, latent)
        self.layers = nn.ModuleList(RelationalMeanLayer(latent, 3) for _ in range(layers))
        self.decoder = nn.Linear(latent, 3)

    def forward(self, batch):
        x_opening, sender_features = typed_node_features(batch)
        h_opening = self.encoder(x_opening)
        senders = [(self.encoder(x), x[..., :3]) for x in sender_features]
        relations = relation_inputs(batch, with_action_relation=True)
        p_opening = batch['opening']
        for layer in self.layers:
            h_opening, senders = layer(h_opening, p_opening, senders, relations)
        return self.decoder(h_opening)


def _mlp(sizes, last_activation=True):
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if last_activation or i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class TwoBranchPointNet(nn.Module):
    def __init__(self, point_channels=(64, 128, 256), head_channels=(128, 64)):
        super().__init__()
        self.opening_local = _mlp((3, point_channels[0]))
        self.opening_global = _mlp(point_channels)
        self.body_branch = _mlp((3,) + tuple(point_channels))
        global_size = 2 * point_channels[-1] + 12
        self.head = _mlp((point_channels[0] + global_size,) + tuple(head_channels) + (3,), last_activation=False)

    def forward(self, batch):
        opening = batch['opening']
        batch_size, n_opening, _ = opening.shape
        local = self.opening_local(opening)
        opening_global = self.opening_global(local).max(dim=1).values
        body_features = self.body_branch(batch['body_all'])
        padding = (1.0 - batch['body_all_mask'])[..., None] * torch.finfo(body_features.dtype).max
        body_global = (body_features - padding).max(dim=1).values  # padded points never win the max
        action = torch.cat([batch['grippers_before'].reshape(batch_size, 6),
                            batch['grippers_after'].reshape(batch_size, 6)], dim=-1)
        global_feature = torch.cat([opening_global, body_global, action], dim=-1)
        per_point = torch.cat([local, global_feature[:, None, :].expand(-1, n_opening, -1)], dim=-1)
        return self.head(per_point)
