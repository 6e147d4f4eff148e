"""The compiled edge-wise attention kernel (dynamics/csrc/sparse_attention.cpp) against the dense torch
attention of the fast path, on the strided views the fast path hands it."""
import pytest
import torch

from garment_insertion_ros.dynamics import fast
from garment_insertion_ros.dynamics.attention import attention_aggregate
from garment_insertion_ros.dynamics.fast import csr_from_mask
from helpers.kernel import import_kernel_or_skip

# Every build builds the kernel, so a missing one fails here (collection error), except where
# helpers/kernel.py says why these tests skip (GIR_ALLOW_MISSING_KERNEL=1, or `colcon test` importing an
# unbuilt source tree).
kernel = import_kernel_or_skip()


def test_the_fast_path_uses_the_kernel_by_default():
    assert fast.native_attention_available()
    torch.manual_seed(0)
    from garment_insertion_ros.dynamics.argcn import ARGCN
    assert fast.FastARGCN(ARGCN(64, 2, 4, 1e-3).eval()).native


def dense_attention(receiver, sender, messages, mask, eps):
    """The project's dense attention (attention.py, the training path) on the kernel's node-major views."""
    heads = receiver.shape[-1]
    values = messages.reshape(*messages.shape[:2], heads, -1).transpose(1, 2)               # (C, K, S, d)
    summed = attention_aggregate(receiver.transpose(1, 2), sender.transpose(1, 2), values, mask[None], eps)
    return summed.transpose(1, 2).reshape(receiver.shape[0] * receiver.shape[1], -1)


def views(dtype, candidates=5, receivers=7, senders=9, heads=4, head_dim=16, seed=0):
    """Receiver, sender and message views into one wide buffer, like the fast path's fused matmul output."""
    generator = torch.Generator().manual_seed(seed)
    width = heads * head_dim
    buffer = torch.randn(candidates, max(receivers, senders), width + 2 * heads + 5, generator=generator,
                         dtype=dtype)
    return (buffer[:, :receivers, width:width + heads], buffer[:, :senders, width + heads:width + 2 * heads],
            buffer[:, :senders, :width])


@pytest.mark.parametrize('dtype', [torch.float64, torch.float32])
@pytest.mark.parametrize('heads, head_dim', [(4, 16), (2, 3)])   # the specialised and the generic kernel
def test_kernel_equals_dense_attention_on_strided_views(dtype, heads, head_dim):
    receiver, sender, messages = views(dtype, heads=heads, head_dim=head_dim)
    mask = (torch.rand(7, 9, generator=torch.Generator().manual_seed(1)) < 0.4).to(dtype)
    mask[3] = 0                                   # a receiver without senders gets no message, not NaN
    out = torch.full((5 * 7, heads * head_dim), float('nan'), dtype=dtype)   # every cell is written
    kernel.attend(receiver, sender, messages, *csr_from_mask(mask), 1e-3, out)
    expected = dense_attention(receiver, sender, messages, mask, 1e-3)
    tolerance = 1e-12 if dtype == torch.float64 else 1e-5
    assert torch.allclose(out, expected, atol=tolerance, rtol=tolerance)
    assert torch.equal(out.view(5, 7, -1)[:, 3], torch.zeros(5, heads * head_dim, dtype=dtype))


def test_all_zero_scores_without_epsilon_give_no_message():
    receiver, sender, messages = views(torch.float64)
    receiver, sender = torch.full_like(receiver, -1.0), torch.full_like(sender, -1.0)   # relu(-2) = 0
    mask = torch.ones(7, 9, dtype=torch.float64)
    out = torch.empty(35, 64, dtype=torch.float64)
    kernel.attend(receiver, sender, messages, *csr_from_mask(mask), 0.0, out)
    assert torch.equal(out, torch.zeros_like(out))
    kernel.attend(receiver, sender, messages, *csr_from_mask(mask), 1e-3, out)       # epsilon: uniform weights
    assert torch.allclose(out.view(5, 7, 64), messages.mean(1, keepdim=True).expand(5, 7, 64), atol=1e-12)


def test_bad_inputs_raise_clear_errors():
    receiver, sender, messages = views(torch.float32)
    indptr, indices = csr_from_mask(torch.ones(7, 9))
    out = torch.empty(35, 64)
    with pytest.raises(RuntimeError, match='out of range'):
        kernel.attend(receiver, sender, messages, indptr, indices + 9, 1e-3, out)
    with pytest.raises(RuntimeError, match='one dtype'):
        kernel.attend(receiver.double(), sender, messages, indptr, indices, 1e-3, out)
    with pytest.raises(RuntimeError, match='indptr has'):
        kernel.attend(receiver, sender, messages, indptr[:-1], indices, 1e-3, out)
    with pytest.raises(RuntimeError, match='last dimension'):
        kernel.attend(receiver.transpose(1, 2).contiguous().transpose(1, 2), sender, messages, indptr, indices,
                      1e-3, out)
