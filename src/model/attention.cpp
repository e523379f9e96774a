#include "egowam/model/attention.h"

#include <cmath>

namespace egowam::model {

AttentionImpl::AttentionImpl(const AttentionOptions& options_) : options(options_) {
  const int64_t d = options.width();
  TORCH_CHECK(options.heads() > 0 && d % options.heads() == 0, "attention width ", d,
              " is not divisible by heads ", options.heads());
  if (options.context_width() == 0) {
    qkv_ = register_module("qkv", torch::nn::Linear(d, 3 * d));
  } else {
    q_ = register_module("q", torch::nn::Linear(d, d));
    kv_ = register_module("kv", torch::nn::Linear(options.context_width(), 2 * d));
  }
  out_ = register_module("out", torch::nn::Linear(d, d));
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& context) {
  TORCH_CHECK(x.dim() == 3 && x.size(2) == options.width(), "attention expects [B, N, ", options.width(),
              "] queries, got ", x.sizes());
  const int64_t b = x.size(0), n = x.size(1), h = options.heads(), dh = options.width() / h;
  torch::Tensor q, k, v;  // each [B, h, N|M, dh]
  if (qkv_) {
    TORCH_CHECK(!context.defined(), "self-attention module given a context");
    auto qkv = qkv_->forward(x).view({b, n, 3, h, dh}).permute({2, 0, 3, 1, 4});  // [3, B, h, N, dh]
    q = qkv[0];
    k = qkv[1];
    v = qkv[2];
  } else {
    TORCH_CHECK(context.defined() && context.dim() == 3 && context.size(0) == b &&
                    context.size(2) == options.context_width(),
                "cross-attention expects a [", b, ", M, ", options.context_width(), "] context, got ",
                context.defined() ? context.sizes() : torch::IntArrayRef{});
    const int64_t m = context.size(1);
    q = q_->forward(x).view({b, n, h, dh}).transpose(1, 2);
    auto kv = kv_->forward(context).view({b, m, 2, h, dh}).permute({2, 0, 3, 1, 4});  // [2, B, h, M, dh]
    k = kv[0];
    v = kv[1];
  }
  const int64_t m = k.size(2);
  // LibTorch's CPU bmm (without MKL) runs one small GEMM per batch*head, with three tensor selects
  // each: for the few-token attentions here that overhead exceeds the arithmetic. Below a size
  // bound the products are broadcast multiplies and sums (the same sums, one kernel each).
  const bool broadcast = n * m * dh <= options.broadcast_limit();
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  auto scores = broadcast ? (q.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * scale      // [B, h, N, M]
                          : torch::matmul(q, k.transpose(-2, -1)) * scale;
  auto weights = torch::softmax(scores, -1);
  if (options.dropout() > 0 && is_training()) weights = torch::dropout(weights, options.dropout(), true);
  auto y = broadcast ? (weights.unsqueeze(-1) * v.unsqueeze(2)).sum(3)           // [B, h, N, dh]
                     : torch::matmul(weights, v);
  return out_->forward(y.transpose(1, 2).reshape({b, n, options.width()}));  // [B, N, D]
}

}  // namespace egowam::model
