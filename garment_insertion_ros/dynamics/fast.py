"""Fast batched ARGCN inference: B candidate actions that share one state (what the MPC evaluates).

Exact rewrites of eqs. 1-4 (each checked against reference.py in fp64 by the tests):
1. The graph depends only on the state, so it is built once and shared by all candidates: only the
   post-action gripper features differ, and the encoder splits into a per-node state term plus a
   per-candidate action term, h0[b, n] = S[n] + A[b]. The first layer's matmuls are therefore done
   once on S and once on A and broadcast (linearity). (After that the body states do depend on the
   candidate: A[b] enters every node, so ReLU(W_0 h_body) has to be run per candidate.)
2. Body points without edges are dropped (they only send, so unconnected ones are invisible), and the
   opening points are reordered so that those with body neighbours come first (a node permutation,
   undone on the output): the body->opening term then lands on a leading slice of the receivers.
3. The score alpha^T [W h_i || W h_j] = (W alpha_recv) . h_i + (W alpha_send) . h_j splits into a
   receiver term and a sender term: K extra columns per node instead of a dot product per edge.
4. W_b_r is applied once per receiver after aggregation (sum_j W_b a_ij m_j = W_b sum_j a_ij m_j), and
   the normaliser of eq. 4 is divided out of the aggregated (K x d_k) result, not out of every edge.
5. Per layer and node type one matmul for the messages and scores, h @ [W_r | score columns] (zero
   columns up to a multiple of 16, never read), and one for W_0 h, written straight into the next
   layer's state buffer, which then accumulates W_b_oo agg in place (addmm_); no body update in the
   last layer.
6. Dense masked attention (K x N_o x senders per candidate) as one batched matmul with 16-wide
   (head-sized) operands; the normaliser is a row sum, not a column of ones (a 17-wide operand makes
   the batched matmul as slow as the 16-wide one plus the sum). The ReLU, epsilon and mask are one clamp
   with per-cell bounds ([eps, inf] on an edge, [0, 0] off it): 25 % less time on the largest tensor
   than clamp_min + mask multiply. (Measured and slower: gathering only the edges' scores with
   index_select/index_copy_, a banded ring layout with shifted views, head-outermost per-head bmm on
   strided messages, and [W_0 ; W_b] as one matmul over a wide [h | agg] state buffer.)
7. All intermediates live in buffers that are reused across layers, chunks and calls (out= everywhere):
   fresh multi-MB tensors per op cost a page fault per 4 KiB on every call. Their views are made once
   per chunk, so a layer is only the arithmetic ops (less Python overhead per call).
8. When the compiled kernel `_sparse_attention` (csrc/sparse_attention.cpp, built by setup.py) is
   there, each relation's attention walks the graph's edges instead of the dense (C, K, N, S) cells
   (4 opening neighbours of 40 on a ring), in one fused pass per layer with no layout copies. The torch
   path of rewrite 6 stays as the fallback and as the kernel's reference in the tests.
Candidates go in chunks (default 256; 128 measured the same within noise).
"""
import math
import threading

import numpy as np
import torch

try:  # optional: setup.py builds it when a compiler is there
    from garment_insertion_ros.dynamics import _sparse_attention
except ImportError:  # pragma: no cover - depends on the build
    _sparse_attention = None


def native_attention_available():
    """True when the compiled edge-wise attention kernel is importable."""
    return _sparse_attention is not None


def csr_from_mask(mask):
    """(N, S) 0/1 adjacency -> (indptr (N + 1,), indices (E,)) int64: the senders of each receiver."""
    edges = torch.nonzero(mask > 0)                       # row-major: grouped by receiver
    indptr = torch.zeros(mask.shape[0] + 1, dtype=torch.int64)
    indptr[1:] = torch.cumsum(torch.bincount(edges[:, 0], minlength=mask.shape[0]), 0)
    return indptr, edges[:, 1].contiguous()


class FastARGCN:
    """Holds the fused weights of a trained 2-relation ARGCN in one dtype."""

    def __init__(self, model, dtype=torch.float32, chunk_size=256, native=None):
        """``native``: use the compiled attention kernel (None: when it is available; False: never)."""
        if model.action_as_relation:
            raise ValueError('the fast path implements ARGCN with the action in the node features')
        if native and _sparse_attention is None:
            raise RuntimeError('the compiled attention kernel garment_insertion_ros.dynamics._sparse_attention '
                               'is not built (re-run `make setup`, which needs a C++ compiler)')
        self.native = _sparse_attention is not None if native is None else bool(native)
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
        self._storage = {}              # name -> flat tensor that only grows (rewrite 7)
        self._lock = threading.Lock()   # the buffers are shared state: one call at a time

    def _fuse_layer(self, layer):
        d_k, heads = layer.head_dim, layer.heads
        cast = lambda t: t.to(self.dtype).contiguous()  # noqa: E731

        def score_projection(r, part):  # (D, K): column k = W^k_r alpha_{k,r}[part]
            w = layer.w_relation[r].to(torch.float64).view(-1, heads, d_k)
            a = layer.alpha[r].to(torch.float64)[:, part * d_k:(part + 1) * d_k]
            return torch.einsum('dkj,kj->dk', w, a)

        def fused(*blocks):  # zero columns up to a multiple of 16 (never read): MKL is faster on such widths
            pad = torch.zeros(len(blocks[0]), -sum(b.shape[1] for b in blocks) % 16, dtype=torch.float64)
            return cast(torch.cat(blocks + (pad,), 1))
        w_oo, w_bo = (layer.w_relation[r].to(torch.float64) for r in (0, 1))
        return {
            # W_oo | oo receiver score | oo sender score | bo receiver score
            'opening': fused(w_oo, score_projection(0, 0), score_projection(0, 1), score_projection(1, 0)),
            'body': fused(w_bo, score_projection(1, 1)),                   # W_bo | bo sender score
            'self': cast(layer.w_self), 'heads_oo': cast(layer.w_heads[0]), 'heads_bo': cast(layer.w_heads[1])}

    def _buffer(self, name, *shape):
        """A contiguous (shape) view of a reused flat buffer; grows when a larger shape comes."""
        size = math.prod(shape)
        if name not in self._storage or self._storage[name].numel() < size:
            self._storage[name] = torch.empty(size, dtype=self.dtype)
        return self._storage[name][:size].view(shape)

    def predict_displacement(self, opening, body, before, after, adj_oo, adj_bo):
        """Centred, normalised inputs: opening (N_o,3), body (M,3) connected points only, before (6,),
        after (B,6); adjacencies (N_o,N_o) and (N_o,M). Returns (B, N_o, 3) displacements."""
        to = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float64)  # noqa: E731
        adj_oo = np.asarray(adj_oo)
        adj_bo = np.asarray(adj_bo).reshape(len(adj_oo), -1)
        touching = adj_bo.sum(1) > 0
        order = np.argsort(~touching, kind='stable')  # receivers with body neighbours first (rewrite 2)
        n_contact = int(touching.sum())
        opening, body, before = to(opening)[order], to(body), to(before)
        if n_contact == 0:
            body = body[:0]
        # contiguous copies: a strided (N, S) mask broadcast over (C, K, N, S) takes a ~5x slower path
        masks = {'oo': torch.as_tensor(adj_oo[order][:, order], dtype=self.dtype).contiguous(),
                 'bo': torch.as_tensor(adj_bo[order[:n_contact]], dtype=self.dtype).contiguous()}
        state_opening = (opening @ self.enc_position + before @ self.enc_before + self.enc_bias).to(self.dtype)
        state_body = (body @ self.enc_position + before @ self.enc_before + self.enc_body_flag
                      + self.enc_bias).to(self.dtype)
        after = torch.as_tensor(np.asarray(after), dtype=self.dtype)
        first = self.layers[0]
        outputs = []
        with torch.no_grad(), self._lock:
            # layer-1 matmuls on the shared state terms, once per call (rewrite 1)
            state_terms = {name: state @ first[weight] for name, state, weight in (
                ('opening', state_opening, 'opening'), ('opening_self', state_opening, 'self'),
                ('body', state_body, 'body'), ('body_self', state_body, 'self'))}
            for start in range(0, len(after), self.chunk_size):
                action = after[start:start + self.chunk_size] @ self.enc_after  # (C, D)
                outputs.append(self._chunk(action, state_terms, masks, n_contact))
        displacement = torch.cat(outputs).to(torch.float64).numpy()  # in the reordered nodes
        restored = np.empty_like(displacement)
        restored[:, order] = displacement
        return restored

    def _attention(self, relation, receiver_term, sender_term, messages, mask):
        """Dense masked attention of one relation, prepared once per chunk: returns a function that runs
        it on the current contents of its input views and gives the (C*N, D) aggregated messages (before
        W_b). receiver_term (C,N,K), sender_term (C,S,K), messages (C,S,D): views of the fused matmul's
        output buffer (the same buffer in every layer); mask (N,S) 0/1. Building the views once per chunk
        rather than per layer takes ~20 % off the Python overhead of a call.
        """
        if self.native:
            return self._native_attention(relation, receiver_term, sender_term, messages, mask)
        c, n_send = messages.shape[0], messages.shape[1]
        n_recv = receiver_term.shape[1]
        k, d_k, eps = self.heads, self.head_dim, self.epsilon
        buffer = lambda name, *shape: self._buffer(relation + name, *shape)  # noqa: E731
        receiver_t, sender_t = receiver_term.transpose(1, 2), sender_term.transpose(1, 2)
        u, v = buffer('u', c, k, n_recv), buffer('v', c, k, n_send)
        u_cell, v_row = u.unsqueeze(-1), v.unsqueeze(-2)
        mass = buffer('mass', c, k, n_recv, n_send)
        total = buffer('total', c, k, n_recv, 1)
        values = buffer('values', c, k, n_send, d_k)
        messages_t = messages.view(c, n_send, k, d_k).transpose(1, 2)
        summed = buffer('summed', c, k, n_recv, d_k)
        mass_3d, values_3d, summed_3d = (t.view(c * k, *t.shape[2:]) for t in (mass, values, summed))
        summed_t = summed.transpose(1, 2)
        aggregated = buffer('aggregated', c, n_recv, k, d_k)
        aggregated_2d = aggregated.view(c * n_recv, k * d_k)
        tiny = torch.finfo(self.dtype).tiny
        # one clamp instead of clamp_min + mask multiply (25 % less time on the largest tensor):
        # bounds [eps, inf] on an edge, [0, 0] off an edge
        floor = mask * eps
        ceiling = torch.where(mask > 0, torch.full_like(mask, math.inf), torch.zeros_like(mask))

        def attend():
            # head-major contiguous copies first: broadcasting strided views is several times slower
            torch.add(receiver_t, eps, out=u)
            v.copy_(sender_t)
            # relu(u + v) + eps == max(u + eps + v, eps) on an edge, 0 off an edge (attention.py)
            torch.add(u_cell, v_row, out=mass)
            torch.clamp(mass, floor, ceiling, out=mass)                                    # (C, K, N, S)
            torch.sum(mass, -1, keepdim=True, out=total).clamp_min_(tiny)  # no neighbours: 0 / tiny = 0
            values.copy_(messages_t)
            torch.bmm(mass_3d, values_3d, out=summed_3d)
            summed.div_(total)
            aggregated.copy_(summed_t)      # back to node-major (C, N, K, d_k), the layout of W_b's input
            return aggregated_2d
        return attend

    def _native_attention(self, relation, receiver_term, sender_term, messages, mask):
        """The same as the dense path, edge by edge in the compiled kernel (rewrite 8)."""
        c, n_recv = receiver_term.shape[0], receiver_term.shape[1]
        indptr, indices = csr_from_mask(mask)
        aggregated = self._buffer(relation + 'aggregated', c * n_recv, self.heads * self.head_dim)
        epsilon = float(self.epsilon)

        def attend():
            _sparse_attention.attend(receiver_term, sender_term, messages, indptr, indices, epsilon, aggregated)
            return aggregated
        return attend

    def _chunk(self, action, state_terms, masks, n_contact):
        d, k = self.latent, self.heads
        c = action.shape[0]
        n, m = len(masks['oo']), masks['bo'].shape[1]
        f_opening = self._buffer('f_opening', c, n, self.layers[0]['opening'].shape[1])
        f_body = self._buffer('f_body', c, m, self.layers[0]['body'].shape[1])
        f_opening_2d, f_body_2d = (f.view(-1, f.shape[-1]) for f in (f_opening, f_body))
        # layer l reads one state buffer and writes the other
        h_opening = [self._buffer('h_opening' + i, c, n, d) for i in '01']
        h_body = [self._buffer('h_body' + i, c, m, d) for i in '01']
        h_opening_2d, h_body_2d = [h.view(c * n, d) for h in h_opening], [h.view(c * m, d) for h in h_body]
        contact_rows = [h[:, :n_contact] for h in h_opening]     # the touching receivers lead (rewrite 2)
        attend_oo = self._attention('oo', f_opening[..., d:d + k], f_opening[..., d + k:d + 2 * k],
                                    f_opening[..., :d], masks['oo'])
        if n_contact:
            attend_bo = self._attention('bo', f_opening[:, :n_contact, d + 2 * k:d + 3 * k], f_body[..., d:d + k],
                                        f_body[..., :d], masks['bo'])
            contact_term = self._buffer('contact', c * n_contact, d)
            contact_term_3d = contact_term.view(c, n_contact, d)
        n_layers = len(self.layers)
        for index, fused in enumerate(self.layers):
            last = index == n_layers - 1
            now, following = index % 2, (index + 1) % 2
            if index == 0:  # S @ W once per call, A @ W per candidate, broadcast (rewrite 1)
                torch.add(state_terms['opening'][None], (action @ fused['opening'])[:, None], out=f_opening)
                torch.add(state_terms['opening_self'][None], (action @ fused['self'])[:, None],
                          out=h_opening[following])
            else:
                torch.mm(h_opening_2d[now], fused['opening'], out=f_opening_2d)
                torch.mm(h_opening_2d[now], fused['self'], out=h_opening_2d[following])   # W_0 h (rewrite 5)
            h_opening_2d[following].addmm_(attend_oo(), fused['heads_oo'])             # + W_b_oo agg, in place
            if n_contact:
                if index == 0:
                    torch.add(state_terms['body'][None], (action @ fused['body'])[:, None], out=f_body)
                    if not last:
                        torch.add(state_terms['body_self'][None], (action @ fused['self'])[:, None],
                                  out=h_body[following])
                else:
                    torch.mm(h_body_2d[now], fused['body'], out=f_body_2d)
                    if not last:  # the body update ReLU(W_0 h) is not needed after the last layer
                        torch.mm(h_body_2d[now], fused['self'], out=h_body_2d[following])
                torch.mm(attend_bo(), fused['heads_bo'], out=contact_term)
                contact_rows[following] += contact_term_3d
                if not last:
                    h_body[following].relu_()
            h_opening[following].relu_()
        return torch.addmm(self.dec_bias, h_opening_2d[n_layers % 2], self.dec_weight).view(c, n, 3)
