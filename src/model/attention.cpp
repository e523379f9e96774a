#include "egowam/model/attention.h"

#include <ATen/Parallel.h>

#include <atomic>
#include <cmath>

#include "egowam/core/error.h"

#ifndef _OPENMP
#error "src/model/attention.cpp must be compiled with OpenMP (src/model/sources.cmake): at::parallel_for spreads the heads"
#endif

namespace egowam::model {
namespace {

// The Fortran BLAS LibTorch itself links (Debian: libblas.so.3, OpenBLAS by scripts/setup.sh;
// src/model/sources.cmake links it too). Weak: a LibTorch without a separate BLAS (a wheel's,
// with MKL inside) leaves it null and the attention takes LibTorch's own path.
extern "C" void sgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
                       const float* alpha, const float* a, const int* lda, const float* b, const int* ldb,
                       const float* beta, float* c, const int* ldc) __attribute__((weak));

// Row-major C [m, n] = alpha op(A) op(B) + beta C on one thread's BLAS call (column-major BLAS
// sees C^T = op(B)^T op(A)^T). lda, ldb, ldc: the row strides of A, B and C as stored.
void gemm_rm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, float alpha, const float* a, int64_t lda,
             const float* b, int64_t ldb, float beta, float* c, int64_t ldc) {
  const int im = static_cast<int>(m), in = static_cast<int>(n), ik = static_cast<int>(k);
  const int ia = static_cast<int>(lda), ib = static_cast<int>(ldb), ic = static_cast<int>(ldc);
  sgemm_(trans_b ? "T" : "N", trans_a ? "T" : "N", &in, &im, &ik, &alpha, b, &ib, a, &ia, &beta, c, &ic);
}

// One head's matrix of a [B, h, rows, cols] tensor with unit column stride: its first element.
struct HeadView {
  explicit HeadView(const torch::Tensor& t) : p(t.data_ptr<float>()), sb(t.stride(0)), sh(t.stride(1)), ld(t.stride(2)) {}
  float* at(int64_t s, int64_t head) const { return p + s * sb + head * sh; }
  float* p;
  int64_t sb, sh, ld;
};

// Head i (= sample * h + head) of a [B, rows, h, dh] buffer: its first row, rows h * dh apart.
template <typename T>
T* head_rows(T* base, int64_t i, int64_t h, int64_t rows, int64_t dh) {
  return base + ((i / h) * rows * h + i % h) * dh;
}

// softmax(q k^T * scale) v per head, as an autograd function: the heads (and samples) spread over
// the intra-op threads, each product one single-threaded BLAS call on the strided q, k and v
// (views of the projections, no copies), one softmax over every head in between, the output
// written straight into [B, N, h, dh] = [B, N, D]. The backward is the same four products per
// head and LibTorch's softmax backward. LibTorch 1.13's CPU bmm without MKL runs one BLAS call
// per head with the BLAS's own threads plus three tensor selects (at batch 1 and two threads an
// attention of 100 tokens and 8 heads of 32 took 0.47 ms that way against 0.12 ms here), and the
// broadcast multiply-and-sum used below a size bound materialises [B, h, N, M, dh] products.
struct HeadsAttention : torch::autograd::Function<HeadsAttention> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& q, const torch::Tensor& k,
                               const torch::Tensor& v, double scale) {
    const int64_t b = q.size(0), h = q.size(1), n = q.size(2), dh = q.size(3), m = k.size(2);
    auto y = torch::empty({b, n, h, dh}, q.options());      // [B, N, h, dh]
    auto scores = torch::empty({b, h, n, m}, q.options());  // [B, h, N, M]
    const HeadView Q(q), K(k), V(v);
    float* sp = scores.data_ptr<float>();
    at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i)
        gemm_rm(false, true, n, m, dh, static_cast<float>(scale), Q.at(i / h, i % h), Q.ld, K.at(i / h, i % h), K.ld,
                0.0f, sp + i * n * m, m);
    });
    auto weights = torch::softmax(scores, -1);  // [B, h, N, M], one vectorised call
    const float* wp = weights.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i)
        gemm_rm(false, false, n, dh, m, 1.0f, wp + i * n * m, m, V.at(i / h, i % h), V.ld, 0.0f,
                head_rows(yp, i, h, n, dh), h * dh);
    });
    ctx->save_for_backward({q, k, v, weights});
    ctx->saved_data["scale"] = scale;
    return y.view({b, n, h * dh});
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &q = saved[0], &k = saved[1], &v = saved[2], &weights = saved[3];
    const float scale = static_cast<float>(ctx->saved_data["scale"].toDouble());
    const int64_t b = q.size(0), h = q.size(1), n = q.size(2), dh = q.size(3), m = k.size(2);
    auto dy = grads[0].contiguous();                       // [B, N, h dh]
    auto dp = torch::empty({b, h, n, m}, q.options());     // dL/dweights
    auto dq = torch::empty({b, n, h, dh}, q.options()), dk = torch::empty({b, m, h, dh}, q.options()),
         dv = torch::empty({b, m, h, dh}, q.options());
    const HeadView Q(q), K(k), V(v);
    const float* wp = weights.data_ptr<float>();
    const float* dyp = dy.data_ptr<float>();
    float *dpp = dp.data_ptr<float>(), *dqp = dq.data_ptr<float>(), *dkp = dk.data_ptr<float>(),
          *dvp = dv.data_ptr<float>();
    const int64_t ld = h * dh;  // row stride of dy, dq, dk, dv
    at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        const float* dyi = head_rows(dyp, i, h, n, dh);
        gemm_rm(false, true, n, m, dh, 1.0f, dyi, ld, V.at(i / h, i % h), V.ld, 0.0f, dpp + i * n * m, m);  // dP = dY V^T
        gemm_rm(true, false, m, dh, n, 1.0f, wp + i * n * m, m, dyi, ld, 0.0f, head_rows(dvp, i, h, m, dh), ld);      // dV = P^T dY
      }
    });
    auto ds = at::_softmax_backward_data(dp, weights, -1, weights.scalar_type());  // dL/dscores
    const float* dsp = ds.data_ptr<float>();
    at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        gemm_rm(false, false, n, dh, m, scale, dsp + i * n * m, m, K.at(i / h, i % h), K.ld, 0.0f, head_rows(dqp, i, h, n, dh), ld);
        gemm_rm(true, false, m, dh, n, scale, dsp + i * n * m, m, Q.at(i / h, i % h), Q.ld, 0.0f, head_rows(dkp, i, h, m, dh), ld);
      }
    });
    return {dq.permute({0, 2, 1, 3}), dk.permute({0, 2, 1, 3}), dv.permute({0, 2, 1, 3}), torch::Tensor()};
  }
};

}  // namespace

bool attention_blas_available() { return sgemm_ != nullptr; }

AttentionImpl::AttentionImpl(const AttentionOptions& options_) : options(options_) {
  const int64_t d = options.width();
  TORCH_CHECK(options.heads() > 0 && d % options.heads() == 0, "attention width ", d,
              " is not divisible by heads ", options.heads());
  if (options.context_width() == 0) {
    qkv_ = register_module("qkv", Dense(d, 3 * d));
  } else {
    q_ = register_module("q", Dense(d, d));
    kv_ = register_module("kv", Dense(options.context_width(), 2 * d));
  }
  out_ = register_module("out", Dense(d, d));
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& context) {
  TORCH_CHECK(x.dim() == 3 && x.size(2) == options.width(), "attention expects [B, N, ", options.width(),
              "] queries, got ", x.sizes());
  if (!qkv_) return forward(x, keys_values(context));
  TORCH_CHECK(!context.defined(), "self-attention module given a context");
  const int64_t b = x.size(0), n = x.size(1), h = options.heads(), dh = options.width() / h;
  auto qkv = qkv_->forward(x).view({b, n, 3, h, dh}).permute({2, 0, 3, 1, 4});  // [3, B, h, N, dh]
  return attend(qkv[0], qkv[1], qkv[2]);
}

KeysValues AttentionImpl::keys_values(const torch::Tensor& context) {
  TORCH_CHECK(kv_, "keys_values of a self-attention module");
  TORCH_CHECK(context.defined() && context.dim() == 3 && context.size(2) == options.context_width(),
              "cross-attention expects a [B, M, ", options.context_width(), "] context, got ",
              context.defined() ? context.sizes() : torch::IntArrayRef{});
  const int64_t b = context.size(0), m = context.size(1), h = options.heads(), dh = options.width() / h;
  auto kv = kv_->forward(context).view({b, m, 2, h, dh}).permute({2, 0, 3, 1, 4});  // [2, B, h, M, dh]
  return {kv[0], kv[1]};
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& x, const KeysValues& kv) {
  TORCH_CHECK(q_, "cross-attention keys and values given to a self-attention module");
  TORCH_CHECK(x.dim() == 3 && x.size(2) == options.width() && kv.k.defined() && kv.k.size(0) == x.size(0),
              "cross-attention expects [B, N, ", options.width(), "] queries for ", kv.k.defined() ? kv.k.size(0) : 0,
              " contexts, got ", x.sizes());
  const int64_t b = x.size(0), n = x.size(1), h = options.heads(), dh = options.width() / h;
  return attend(q_->forward(x).view({b, n, h, dh}).transpose(1, 2), kv.k, kv.v);
}

// q [B, h, N, dh], k and v [B, h, M, dh] -> [B, N, D].
torch::Tensor AttentionImpl::attend(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v) {
  const int64_t b = q.size(0), n = q.size(2), dh = q.size(3);
  const int64_t m = k.size(2);
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  const bool dropout = options.dropout() > 0 && is_training();
  if (kernels().attention == AttentionKernel::kHeads && sgemm_ != nullptr && !dropout && q.device().is_cpu() &&
      q.scalar_type() == torch::kFloat && k.scalar_type() == torch::kFloat && v.scalar_type() == torch::kFloat &&
      q.stride(3) == 1 && k.stride(3) == 1 && v.stride(3) == 1)
    return out_->forward(HeadsAttention::apply(q, k, v, scale));
  // LibTorch's own ops: CPU bmm (without MKL) runs one small GEMM per batch*head, with three
  // tensor selects each; below a size bound the products are broadcast multiplies and sums. Not
  // on a GPU: one batched GEMM there, which also sums bf16 products in fp32 under autocast.
  const bool broadcast = q.device().is_cpu() && n * m * dh <= options.broadcast_limit();
  auto scores = broadcast ? (q.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * scale      // [B, h, N, M]
                          : torch::matmul(q, k.transpose(-2, -1)) * scale;
  auto weights = torch::softmax(scores, -1);
  if (dropout) weights = torch::dropout(weights, options.dropout(), true);
  auto y = broadcast ? (weights.unsqueeze(-1) * v.unsqueeze(2)).sum(3)           // [B, h, N, dh]
                     : torch::matmul(weights, v);
  return out_->forward(y.transpose(1, 2).reshape({b, n, options.width()}));  // [B, N, D]
}

}  // namespace egowam::model
