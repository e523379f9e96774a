#pragma once
// Multi-head attention written with matmul + softmax (the API common to LibTorch 1.13 and
// 2.x; scaled_dot_product_attention is 2.x only). Self-attention when no context is given.
#include <torch/torch.h>

#include <string>

#include "egowam/model/dense.h"
#include "egowam/model/kernels.h"

namespace egowam::model {

/// Whether the BLAS sgemm the kHeads kernel calls is linked (model/kernels.h: kernels().attention
/// picks the kernel).
bool attention_blas_available();

struct AttentionOptions {
  AttentionOptions(int64_t width, int64_t heads) : width_(width), heads_(heads) {}
  /// Width of the queries (and of the output).
  TORCH_ARG(int64_t, width);
  /// Number of heads; must divide width.
  TORCH_ARG(int64_t, heads);
  /// Width of the keys/values' source; 0: same as width (self-attention).
  TORCH_ARG(int64_t, context_width) = 0;
  /// Dropout on the attention weights. Default: 0
  TORCH_ARG(double, dropout) = 0.0;
  /// Queries x keys x head width at or below which the two products are broadcast multiplies and
  /// sums instead of batched matmuls (faster for few tokens on CPU); 0: always matmul.
  TORCH_ARG(int64_t, broadcast_limit) = 8192;
};

/// A cross-attention's keys and values over one context, each [B, h, M, dh]: computed once and
/// reused while the context stays the same (the action head's Euler steps).
struct KeysValues {
  torch::Tensor k, v;
};

class AttentionImpl : public torch::nn::Module {
 public:
  explicit AttentionImpl(const AttentionOptions& options);
  /// x [B, N, D]; context [B, M, Dc] (undefined: self-attention over x) -> [B, N, D].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context = {});
  /// Cross-attention over precomputed keys and values (keys_values) -> [B, N, D].
  torch::Tensor forward(const torch::Tensor& x, const KeysValues& kv);
  /// A cross-attention's keys and values over `context` [B, M, Dc].
  KeysValues keys_values(const torch::Tensor& context);
  AttentionOptions options;

 private:
  torch::Tensor attend(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v);
  Dense q_ = nullptr, kv_ = nullptr, qkv_ = nullptr, out_ = nullptr;
};
TORCH_MODULE(Attention);

}  // namespace egowam::model
