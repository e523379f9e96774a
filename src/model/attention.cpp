#include "egowam/model/attention.h"

#include <ATen/Parallel.h>

#include <cmath>

namespace egowam::model {
namespace {

// Without autograd on CPU: softmax(q k^T * scale) v with the heads (and samples) spread over the
// intra-op threads, each head's two products one single-threaded GEMM on strided views, written
// straight into the [B, N, h, dh] = [B, N, D] output. LibTorch 1.13's CPU bmm without MKL runs
// one BLAS call per head with the BLAS's own threads, which at batch 1 and two threads made an
// attention slower than at one (0.48 vs 0.24 ms for 100 tokens, 8 heads of 32).
torch::Tensor attend_by_head(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v, double scale) {
  const int64_t b = q.size(0), h = q.size(1), n = q.size(2), dh = q.size(3), m = k.size(2);
  auto y = torch::empty({b, n, h, dh}, q.options());      // [B, N, h, dh]
  auto scores = torch::empty({b, h, n, m}, q.options());  // [B, h, N, M]
  auto weights = torch::empty_like(scores);
  at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const int64_t s = i / h, head = i % h;
      auto qi = q[s][head], ki = k[s][head], vi = v[s][head];  // [N, dh], [M, dh], [M, dh]
      auto si = scores[s][head], wi = weights[s][head];        // [N, M]
      at::addmm_out(si, si, qi, ki.t(), /*beta=*/0, /*alpha=*/scale);
      at::_softmax_out(wi, si, -1, false);
      auto yi = y.select(0, s).select(1, head);  // [N, dh], rows D apart
      at::mm_out(yi, wi, vi);
    }
  });
  return y.view({b, n, h * dh});
}

}  // namespace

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
  // LibTorch's CPU bmm (without MKL) runs one small GEMM per batch*head, with three tensor selects
  // each: for the few-token attentions here that overhead exceeds the arithmetic. Below a size
  // bound the products are broadcast multiplies and sums (the same sums, one kernel each).
  const bool broadcast = n * m * dh <= options.broadcast_limit();
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  if (!broadcast && !torch::GradMode::is_enabled() && !(options.dropout() > 0 && is_training()) && q.device().is_cpu() && q.scalar_type() == torch::kFloat &&
      k.scalar_type() == torch::kFloat && v.scalar_type() == torch::kFloat && q.stride(3) == 1 && k.stride(3) == 1 &&
      v.stride(3) == 1)
    return out_->forward(attend_by_head(q, k, v, scale));  // dropout is a no-op without training
  auto scores = broadcast ? (q.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * scale      // [B, h, N, M]
                          : torch::matmul(q, k.transpose(-2, -1)) * scale;
  auto weights = torch::softmax(scores, -1);
  if (options.dropout() > 0 && is_training()) weights = torch::dropout(weights, options.dropout(), true);
  auto y = broadcast ? (weights.unsqueeze(-1) * v.unsqueeze(2)).sum(3)           // [B, h, N, dh]
                     : torch::matmul(weights, v);
  return out_->forward(y.transpose(1, 2).reshape({b, n, options.width()}));  // [B, N, D]
}

}  // namespace egowam::model
