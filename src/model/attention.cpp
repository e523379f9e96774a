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
  auto scores = broadcast ? (q.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * scale      // [B, h, N, M]
                          : torch::matmul(q, k.transpose(-2, -1)) * scale;
  auto weights = torch::softmax(scores, -1);
  if (options.dropout() > 0 && is_training()) weights = torch::dropout(weights, options.dropout(), true);
  auto y = broadcast ? (weights.unsqueeze(-1) * v.unsqueeze(2)).sum(3)           // [B, h, N, dh]
                     : torch::matmul(weights, v);
  return out_->forward(y.transpose(1, 2).reshape({b, n, options.width()}));  // [B, N, D]
}

}  // namespace egowam::model
