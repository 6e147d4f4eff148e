"""The attention normalisation of eq. 4, with the all-zero-score case defined.

Eq. 4 divides ReLU scores by their sum over the neighbourhood. With ReLU every score of a receiver can
be exactly zero (all pre-activations negative); eq. 4 is then 0/0. We add a small uniform mass
``epsilon`` to every existing edge:

    a_ij = (relu(e_ij) + epsilon) / (sum_m relu(e_im) + epsilon * |N_i|)

- it equals eq. 4 up to a relative O(epsilon * |N_i| / sum_m relu(e_im)) when the scores are not all
  zero (epsilon = 1e-3 against scores of order 0.1-10);
- when all scores are zero it gives uniform weights 1/|N_i| (the RGCN normalisation) instead of NaN;
- unlike a hard "if sum == 0 then uniform" switch it is continuous in the scores, so tiny rounding
  differences between fp32 and fp64, or between the reference and the fast path, cannot flip a
  receiver from "one neighbour takes all the weight" to "uniform" (the flip the prototype measured);
- a receiver with no neighbours under a relation gets weights 0: no message, as in eq. 1.
"""
import torch


def attention_aggregate(receiver_term, sender_term, values, adjacency, epsilon):
    """Dense masked attention of one relation, head-major layout.

    receiver_term (B, K, N) and sender_term (B, K, S): the two halves of alpha^T [W h_i || W h_j];
    values (B, K, S, d_k): W^k h_j; adjacency (B or 1, N, S) 0/1. Returns sum_j a_ij W^k h_j as
    (B, K, N, d_k). The weights are applied unnormalised and the per-receiver total divided out of
    the (small) aggregated result: the same numbers as normalising every edge first, at a fraction of
    the cost (forward and backward). A receiver without neighbours gets 0.
    """
    scores = torch.relu(receiver_term[..., :, None] + sender_term[..., None, :])    # (B, K, N, S)
    mass = (scores + epsilon) * adjacency[:, None]
    total = mass.sum(-1, keepdim=True)
    return (mass @ values) / total.clamp_min(torch.finfo(mass.dtype).tiny)


def edge_attention_weights(scores, receivers, n_receivers, epsilon):
    """The same normalisation on an edge list: scores (E, K), receivers (E,) -> weights (E, K)."""
    mass = scores + epsilon
    total = torch.zeros((n_receivers,) + scores.shape[1:], dtype=scores.dtype).index_add_(0, receivers, mass)
    return mass / total[receivers]
