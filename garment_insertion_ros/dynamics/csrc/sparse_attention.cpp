// Edge-wise ARGCN attention of one relation for C candidates that share one graph (eqs. 2-4), fused.
//
// The torch fast path (fast.py) evaluates the attention densely over every receiver x sender pair: on a
// ring with 4 neighbours per point that is 10x more score cells than edges, and the elementwise passes
// over the (C, K, N, S) tensor plus its layout copies took about half of a call. This kernel walks the
// edges (CSR by receiver) instead and accumulates every head's weighted messages in one pass:
//
//   w[c,n,s,k]  = relu(u[c,n,k] + v[c,s,k]) + eps          (s a sender of receiver n)
//   out[c,n,k,:] = sum_s w[c,n,s,k] * m[c,s,k,:] / sum_s w[c,n,s,k]     (0 for a receiver without edges)
//
// which is exactly what the dense path computes (attention.py, fast.py rewrite 6). Inputs may be strided
// views (the fused matmul's output buffer) as long as their last dimension is contiguous.
#include <torch/extension.h>

#include <ATen/Parallel.h>

#include <vector>

namespace {

// HEADS and HEAD_DIM are compile-time constants in the common case (ARGCN: 4 x 16), so the inner loops
// unroll into a few vector FMAs; 0 means "given at run time" (any other architecture).
template <typename scalar_t, int HEADS, int HEAD_DIM>
__attribute__((always_inline)) inline void attend_rows(
    const scalar_t* __restrict__ receiver, int64_t r_c, int64_t r_n, const scalar_t* __restrict__ sender,
    int64_t s_c, int64_t s_s, const scalar_t* __restrict__ messages, int64_t m_c, int64_t m_s,
    const int64_t* __restrict__ indptr, const int64_t* __restrict__ indices, scalar_t* __restrict__ out,
    int64_t c_begin, int64_t c_end, int64_t n_receivers, int64_t runtime_heads, int64_t runtime_head_dim,
    scalar_t eps) {
  const int64_t heads = HEADS ? HEADS : runtime_heads;
  const int64_t head_dim = HEAD_DIM ? HEAD_DIM : runtime_head_dim;
  const int64_t width = heads * head_dim;
  constexpr int64_t kMaxHeads = 64, kMaxWidth = 1024;
  scalar_t weight[kMaxHeads], total[kMaxHeads], column_weight[kMaxWidth];
  for (int64_t c = c_begin; c < c_end; ++c) {
    for (int64_t n = 0; n < n_receivers; ++n) {
      scalar_t* __restrict__ o = out + (c * n_receivers + n) * width;
      for (int64_t j = 0; j < width; ++j) o[j] = 0;
      for (int64_t k = 0; k < heads; ++k) total[k] = 0;
      const scalar_t* __restrict__ u = receiver + c * r_c + n * r_n;
      for (int64_t e = indptr[n]; e < indptr[n + 1]; ++e) {
        const int64_t s = indices[e];
        const scalar_t* __restrict__ v = sender + c * s_c + s * s_s;
        const scalar_t* __restrict__ m = messages + c * m_c + s * m_s;
        for (int64_t k = 0; k < heads; ++k) {
          const scalar_t score = u[k] + v[k];
          weight[k] = (score > 0 ? score : scalar_t(0)) + eps;
          total[k] += weight[k];
        }
        // every column's head weight first, then one contiguous multiply-add over the whole row: written
        // per head, GCC vectorised across heads with shuffles and ran 3x slower
        for (int64_t k = 0; k < heads; ++k) {
          for (int64_t j = 0; j < head_dim; ++j) column_weight[k * head_dim + j] = weight[k];
        }
        for (int64_t j = 0; j < width; ++j) o[j] += column_weight[j] * m[j];
      }
      for (int64_t k = 0; k < heads; ++k) {
        if (total[k] > 0) {
          const scalar_t inverse = scalar_t(1) / total[k];
          for (int64_t j = 0; j < head_dim; ++j) o[k * head_dim + j] *= inverse;
        }
      }
    }
  }
}

// The float kernel is compiled for several instruction sets and picked at load time (GCC function
// multi-versioning), so one build runs at full vector width on the machine it runs on, and still runs
// on an older one.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define GIR_TARGET_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define GIR_TARGET_CLONES
#endif

#define GIR_ROW_ARGS(T)                                                                                     \
  const T *r, int64_t r_c, int64_t r_n, const T *s, int64_t s_c, int64_t s_s, const T *m, int64_t m_c,     \
      int64_t m_s, const int64_t *ip, const int64_t *ix, T *o, int64_t begin, int64_t end, int64_t n,       \
      int64_t heads, int64_t head_dim, double eps
#define GIR_ROW_CALL(T, H, D)                                                                               \
  attend_rows<T, H, D>(r, r_c, r_n, s, s_c, s_s, m, m_c, m_s, ip, ix, o, begin, end, n, heads, head_dim,    \
                       static_cast<T>(eps))

GIR_TARGET_CLONES
void run_rows(GIR_ROW_ARGS(float)) {
  if (heads == 4 && head_dim == 16) {
    GIR_ROW_CALL(float, 4, 16);
  } else {
    GIR_ROW_CALL(float, 0, 0);
  }
}

void run_rows(GIR_ROW_ARGS(double)) {
  if (heads == 4 && head_dim == 16) {
    GIR_ROW_CALL(double, 4, 16);
  } else {
    GIR_ROW_CALL(double, 0, 0);
  }
}

void check_view(const torch::Tensor& t, const char* name, int64_t candidates, int64_t width) {
  TORCH_CHECK(t.dim() == 3, name, " must be (C, nodes, width), got ", t.dim(), " dimensions");
  TORCH_CHECK(t.size(0) == candidates && t.size(2) == width, name, " has shape ", t.sizes(),
              ", expected (", candidates, ", *, ", width, ")");
  TORCH_CHECK(t.stride(2) == 1, name, " must be contiguous in its last dimension");
}

}  // namespace

// receiver (C, N, K), sender (C, S, K), messages (C, S, K * head_dim): views with a contiguous last
// dimension; indptr (N + 1) and indices (E) int64: the senders of each receiver; out (C * N, K * head_dim)
// contiguous, overwritten.
void attend(torch::Tensor receiver, torch::Tensor sender, torch::Tensor messages, torch::Tensor indptr,
            torch::Tensor indices, double eps, torch::Tensor out) {
  const int64_t c = receiver.size(0), n = receiver.size(1), heads = receiver.size(2);
  const int64_t width = messages.size(2);
  TORCH_CHECK(heads > 0 && heads <= 64, "head count ", heads, " outside 1-64");
  TORCH_CHECK(width <= 1024 && width % heads == 0, "messages width ", width,
              " must be at most 1024 and a multiple of the head count ", heads);
  check_view(receiver, "receiver", c, heads);
  check_view(sender, "sender", c, heads);
  check_view(messages, "messages", c, width);
  TORCH_CHECK(sender.size(1) == messages.size(1), "sender and messages disagree on the sender count");
  TORCH_CHECK(receiver.scalar_type() == sender.scalar_type() && sender.scalar_type() == messages.scalar_type()
              && messages.scalar_type() == out.scalar_type(), "all float tensors must have one dtype");
  TORCH_CHECK(indptr.scalar_type() == torch::kInt64 && indices.scalar_type() == torch::kInt64
              && indptr.is_contiguous() && indices.is_contiguous(), "indptr and indices must be contiguous int64");
  TORCH_CHECK(indptr.numel() == n + 1, "indptr has ", indptr.numel(), " entries for ", n, " receivers");
  TORCH_CHECK(out.is_contiguous() && out.numel() == c * n * width, "out must be contiguous (C * N, width)");
  const int64_t* ip = indptr.data_ptr<int64_t>();
  TORCH_CHECK(ip[0] == 0 && ip[n] == indices.numel(), "indptr does not span indices");
  if (indices.numel()) {
    TORCH_CHECK(indices.min().item<int64_t>() >= 0 && indices.max().item<int64_t>() < sender.size(1),
                "a sender index is out of range");
  }
  const int64_t head_dim = width / heads;
  const int64_t* ix = indices.data_ptr<int64_t>();
  AT_DISPATCH_FLOATING_TYPES(out.scalar_type(), "gir_sparse_attention", [&] {
    const scalar_t* r = receiver.data_ptr<scalar_t>();
    const scalar_t* s = sender.data_ptr<scalar_t>();
    const scalar_t* m = messages.data_ptr<scalar_t>();
    scalar_t* o = out.data_ptr<scalar_t>();
    const int64_t r_c = receiver.stride(0), r_n = receiver.stride(1);
    const int64_t s_c = sender.stride(0), s_s = sender.stride(1);
    const int64_t m_c = messages.stride(0), m_s = messages.stride(1);
    at::parallel_for(0, c, 8, [&](int64_t begin, int64_t end) {
      run_rows(r, r_c, r_n, s, s_c, s_s, m, m_c, m_s, ip, ix, o, begin, end, n, heads, head_dim, eps);
    });
  });
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, module) {
  module.doc() = "Edge-wise fused ARGCN attention (garment_insertion_ros.dynamics.fast)";
  // The GIL is released: a node's executor threads go on while a prediction runs.
  module.def("attend", &attend, "fused edge-wise attention of one relation",
             pybind11::call_guard<pybind11::gil_scoped_release>());
}
