#pragma once
// The transformer block every part uses: pre-norm self-attention, optional cross-attention
// to a context, MLP; optional adaptive LayerNorm (DiT's adaLN-Zero) from a conditioning
// vector per sample [B, C] or per token [B, N, C]; stochastic depth.
#include <torch/torch.h>

#include <functional>

#include "egowam/model/attention.h"
#include "egowam/model/dense.h"

namespace egowam::model {

struct BlockOptions {
  BlockOptions(int64_t width, int64_t heads) : width_(width), heads_(heads) {}
  TORCH_ARG(int64_t, width);
  TORCH_ARG(int64_t, heads);
  /// Hidden width of the MLP as a multiple of width. Default: 4
  TORCH_ARG(double, mlp_ratio) = 4.0;
  /// Dropout after attention and MLP. Default: 0
  TORCH_ARG(double, dropout) = 0.0;
  /// Probability of skipping the residual branches for a sample (training only). Default: 0
  TORCH_ARG(double, drop_path) = 0.0;
  /// Width of a cross-attention context; 0: no cross-attention.
  TORCH_ARG(int64_t, context_width) = 0;
  /// Width of an adaLN conditioning vector; 0: plain LayerNorm.
  TORCH_ARG(int64_t, cond_width) = 0;
  /// Where the block's per-sample draws (dropout, drop-path; model/draws.h) take their sites:
  /// blocks fed the same seeds draw apart when their draw_site differs. Default: 0
  TORCH_ARG(uint64_t, draw_site) = 0;
};

class BlockImpl : public torch::nn::Module {
 public:
  explicit BlockImpl(const BlockOptions& options);
  /// x [B, N, D]; context [B, M, Dc] when cross-attending; cond [B, C] or [B, N, C] with
  /// adaLN -> [B, N, D]. seeds [B] (int64, CPU): each sample's seed for the block's dropout and
  /// drop-path in training (model/draws.h); undefined: the global generator.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context = {}, const torch::Tensor& cond = {},
                        const torch::Tensor& seeds = {});
  /// The same with the cross-attention's keys and values over the context precomputed.
  torch::Tensor forward(const torch::Tensor& x, const KeysValues& context, const torch::Tensor& cond = {},
                        const torch::Tensor& seeds = {});
  /// The cross-attention's keys and values over `context` (a block that cross-attends).
  KeysValues keys_values(const torch::Tensor& context);
  BlockOptions options;

 private:
  // The block with `cross(x_normed)` as its cross-attention (undefined function: none).
  torch::Tensor run(const torch::Tensor& x, const std::function<torch::Tensor(const torch::Tensor&)>& cross,
                    const torch::Tensor& cond, const torch::Tensor& seeds);

  torch::nn::LayerNorm norm1_ = nullptr, norm_cross_ = nullptr, norm2_ = nullptr;
  Attention self_attn_ = nullptr, cross_attn_ = nullptr;
  Dense fc1_ = nullptr, fc2_ = nullptr, modulation_ = nullptr;
};
TORCH_MODULE(Block);

/// LayerNorm without affine parameters followed by x * (1 + scale) + shift; shift/scale
/// [B, D] or [B, N, D].
torch::Tensor modulate(const torch::Tensor& x_normed, const torch::Tensor& shift, const torch::Tensor& scale);

}  // namespace egowam::model
