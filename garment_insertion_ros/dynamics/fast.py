"""Fast batched ARGCN inference: B candidate actions that share one state (what the MPC evaluates).

Exact rewrites of eqs. 1-4 (each checked against reference.py in fp64 by the tests):
1. The graph depends only on the state, so it is built once and shared by all candidates: only the
   post-action gripper features differ, and the encoder splits into a per-node state term plus a
   per-candidate action term, h0[b, n] = S[n] + A[b]. The first layer's matmuls are therefore done
   once on S and once on A and broadcast (linearity).
2. Body points without edges are dropped (they only send, so unconnected ones are invisible).
3. The score alpha^T [W h_i || W h_j] = (W alpha_recv) . h_i + (W alpha_send) . h_j splits into a
   receiver term and a sender term: one extra K-column projection per node instead of a per-edge dot.
4. W_b_r is applied once per receiver after aggregation (sum_j W_b a_ij m_j = W_b sum_j a_ij m_j).
5. Per layer, every product with an opening node's state is one fused matmul
   h @ [W_0 | W_oo | score projections] (and h_body @ [W_0 | W_bo | score projection]); the two
   relations' W_b are one (2D x D) matmul; the last layer skips the body self-update (unused).
6. Aggregation is a dense masked attention matrix (K heads x N_o x senders) times the messages
   (batched matmul), candidates in chunks (default 256: at 40x200 on 2 idle cores, 64 -> 3,600,
   128 -> 5,800, 256 -> 6,000 candidates/s; fewer, larger ops also scale better over 2 threads).
"""
import numpy as np
import torch


class FastARGCN:
    """Holds the fused weights of a trained 2-relation ARGCN in one dtype."""

    def __init__(self, model, dtype=torch.float32, chunk_size=256):
        if model.action_as_relation:
            raise ValueError('the fast path implements ARGCN with the action in the node features')
        self.dtype, self.chunk_size = dtype, chunk_size
        self.layers = []
        with torch.no_grad():
            w_enc = model.encoder.weight.T.to(torch.float64)  # (16, D): pos 0:3, before 3:9, after 9:15, flag 15
            self.enc_position, self.enc_before = w_enc[0:3], w_enc[3:9]
            self.enc_after, self.enc_body_flag = w_enc[9:15], w_enc[15]
            self.enc_bias = model.encoder.bias.to(torch.float64)
            for layer in model.layers:
                self.layers.append(self._fuse_layer(layer))
            self.dec_weight = model.decoder.weight.T.to(dtype).contiguous()
            self.dec_bias = model.decoder.bias.to(dtype)
            self.enc_after = self.enc_after.to(dtype)
        first = model.layers[0]
        self.latent, self.heads, self.head_dim, self.epsilon = first.latent, first.heads, first.head_dim, first.epsilon

    def _fuse_layer(self, layer):
        d_k, heads = layer.head_dim, layer.heads

        def score_projection(r, part):  # (D, K): column k = W^k_r alpha_{k,r}[part]
            w = layer.w_relation[r].to(torch.float64).view(-1, heads, d_k)
            a = layer.alpha[r].to(torch.float64)[:, part * d_k:(part + 1) * d_k]
            return torch.einsum('dkj,kj->dk', w, a)
        w_self = layer.w_self.to(torch.float64)
        w_oo, w_bo = (layer.w_relation[r].to(torch.float64) for r in (0, 1))
        opening = torch.cat([w_self, w_oo, score_projection(0, 0), score_projection(0, 1), score_projection(1, 0)], 1)
        body = torch.cat([w_self, w_bo, score_projection(1, 1)], 1)
        heads_out = torch.cat([layer.w_heads[0], layer.w_heads[1]], 0).to(torch.float64)
        cast = lambda t: t.to(self.dtype).contiguous()  # noqa: E731
        return {'opening': cast(opening), 'body': cast(body), 'body_last': cast(body[:, w_self.shape[1]:]),
                'heads': cast(heads_out)}

    def predict_displacement(self, opening, body, before, after, adj_oo, adj_bo):
        """Centred, normalised inputs: opening (N_o,3), body (M,3) connected points only, before (6,),
        after (B,6); adjacencies (N_o,N_o) and (N_o,M). Returns (B, N_o, 3) displacements."""
        to = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float64)  # noqa: E731
        opening, body, before = to(opening), to(body), to(before)
        adj_bo = np.asarray(adj_bo).reshape(len(opening), -1)
        contact_rows = np.flatnonzero(adj_bo.sum(1) > 0)  # receivers without body neighbours get no bo term
        structure = {
            'adj_oo': torch.as_tensor(np.asarray(adj_oo), dtype=self.dtype),
            'adj_bo': torch.as_tensor(adj_bo[contact_rows], dtype=self.dtype),
            'contact_rows': torch.as_tensor(contact_rows, dtype=torch.long),
            'full_contact': len(contact_rows) == len(opening),
        }
        state_opening = (opening @ self.enc_position + before @ self.enc_before + self.enc_bias).to(self.dtype)
        state_body = (body @ self.enc_position + before @ self.enc_before + self.enc_body_flag
                      + self.enc_bias).to(self.dtype)
        if len(contact_rows) == 0:
            state_body = state_body[:0]
        after = torch.as_tensor(np.asarray(after), dtype=self.dtype)
        first = self.layers[0]
        # layer-1 matmuls on the shared state terms, once per call (rewrite 1)
        first_opening, first_body = state_opening @ first['opening'], state_body @ first['body']
        outputs = []
        with torch.no_grad():
            for start in range(0, len(after), self.chunk_size):
                action = after[start:start + self.chunk_size] @ self.enc_after  # (C, D)
                outputs.append(self._chunk(action, first_opening, first_body, structure))
        return torch.cat(outputs).to(torch.float64).numpy()

    def _attend(self, receiver_term, sender_term, messages, adjacency):
        """Dense masked attention of one relation -> (C, N, D) aggregated messages (before W_b).

        receiver_term (C,N,K), sender_term (C,S,K), messages (C,S,D), adjacency (N,S). The weights'
        normaliser comes out of the same batched matmul through a column of ones appended to the
        messages, and the division happens on the (small) aggregated result, not on every edge.
        """
        c, n_send = messages.shape[0], messages.shape[1]
        eps, k, d_k = self.epsilon, self.heads, self.head_dim
        # relu(u + v) + eps == max(u + eps + v, eps): one broadcast add and one in-place clamp
        # head-major contiguous copies first: broadcasting strided views is several times slower
        receiver_term = (receiver_term + eps).transpose(1, 2).contiguous().unsqueeze(-1)
        sender_term = sender_term.transpose(1, 2).contiguous().unsqueeze(-2)
        mass = receiver_term + sender_term
        mass.clamp_min_(eps).mul_(adjacency)                                      # (C, K, N, S)
        values = torch.cat([messages.view(c, n_send, k, d_k).transpose(1, 2),
                            messages.new_ones(c, k, n_send, 1)], dim=-1)          # (C, K, S, d_k + 1)
        summed = mass @ values
        n_recv = summed.shape[2]
        # divide and transpose back to node-major in one pass: write into a (C, N, K, d_k) tensor's view
        aggregated = summed.new_empty(c, n_recv, k, d_k)
        torch.div(summed[..., :d_k], summed[..., d_k:].clamp_min(torch.finfo(mass.dtype).tiny),
                  out=aggregated.transpose(1, 2))
        return aggregated.view(c, n_recv, self.latent)

    def _chunk(self, action, first_opening, first_body, structure):
        d, k = self.latent, self.heads
        c = action.shape[0]
        contact = len(structure['contact_rows']) > 0
        rows = structure['contact_rows']
        h_opening = h_body = None
        n_layers = len(self.layers)
        for index, fused in enumerate(self.layers):
            last = index == n_layers - 1
            if index == 0:
                f_open = first_opening[None] + (action @ fused['opening'])[:, None]
                f_body = first_body[None] + (action @ fused['body'])[:, None] if contact else None
                if contact and last:
                    f_body = f_body[..., d:]
            else:
                f_open = h_opening @ fused['opening']
                f_body = h_body @ (fused['body_last'] if last else fused['body']) if contact else None
            self_term, msg_oo = f_open[..., :d], f_open[..., d:2 * d]
            u_oo, v_oo, u_bo = (f_open[..., 2 * d + i * k:2 * d + (i + 1) * k] for i in range(3))
            w_heads = fused['heads']
            out = self._attend(u_oo, v_oo, msg_oo, structure['adj_oo']) @ w_heads[:d]
            out += self_term
            if contact:
                body_rest = f_body if last else f_body[..., d:]   # f_body lacks W_0 columns in the last layer
                if not structure['full_contact']:
                    u_bo = u_bo.index_select(1, rows)
                contact_term = self._attend(u_bo, body_rest[..., d:], body_rest[..., :d], structure['adj_bo'])
                contact_term = contact_term @ w_heads[d:]
                if structure['full_contact']:
                    out += contact_term
                else:
                    out.index_add_(1, rows, contact_term)
                if not last:
                    h_body = torch.relu(f_body[..., :d])
            h_opening = out.relu_()
        return h_opening @ self.dec_weight + self.dec_bias
