#pragma once
// `dino`: an RAE-style wide DDT head for high-channel DINO patch features [B, N, D_feat]
// (paper Sec. 4.2). A deep narrow stage runs over the noisy target tokens with adaLN(tau)
// and cross-attention to the trunk's future tokens, giving one condition per token; a
// wide shallow decoder (width >= D_feat) then denoises with per-token adaptive LayerNorm
// from that condition. Noise prediction: L = |eps - eps_psi(s^tau, tau, z)|^2.
#include <torch/torch.h>

#include "egowam/model/block.h"
#include "egowam/model/dense.h"
#include "egowam/model/embedding.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {

struct DinoDdtOptions {
  DinoDdtOptions(int64_t tokens, int64_t feature_dim, int64_t context_width)
      : tokens_(tokens), feature_dim_(feature_dim), context_width_(context_width) {}
  /// Patch tokens N and feature channels D_feat of the target.
  TORCH_ARG(int64_t, tokens);
  TORCH_ARG(int64_t, feature_dim);
  /// Width of the trunk's future tokens.
  TORCH_ARG(int64_t, context_width);
  /// Deep narrow stage.
  TORCH_ARG(int64_t, width) = 128;
  TORCH_ARG(int64_t, depth) = 2;
  TORCH_ARG(int64_t, heads) = 4;
  /// Wide shallow decoder.
  TORCH_ARG(int64_t, wide_width) = 512;
  TORCH_ARG(int64_t, wide_depth) = 1;
  TORCH_ARG(int64_t, wide_heads) = 8;
  TORCH_ARG(double, mlp_ratio) = 4.0;
};

class DinoDdtImpl : public WorldHeadImpl {
 public:
  explicit DinoDdtImpl(const DinoDdtOptions& options);
  /// s_tau [B, N, D_feat], tau [B], future [B, n_f, Dc] -> eps_hat [B, N, D_feat].
  torch::Tensor forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future);
  std::pair<torch::Tensor, torch::Tensor> loss(const torch::Tensor& future, const WorldTarget& target,
                                               std::array<int64_t, 2> image_hw) override;
  torch::Tensor sample(const torch::Tensor& future, const WorldTarget& condition, const torch::Tensor& noise,
                       int64_t steps, std::array<int64_t, 2> image_hw) override;
  std::vector<int64_t> target_shape(int64_t b) const override;
  WorldTarget random_target(int64_t b, std::array<int64_t, 2> image_hw) const override;
  double flops(int64_t future_tokens, int64_t context_width) const override;
  DinoDdtOptions options;

 private:
  Dense in_narrow_ = nullptr, in_wide_ = nullptr, cond_wide_ = nullptr, final_mod_ = nullptr,
                    out_ = nullptr;
  TimeEmbedder time_narrow_ = nullptr, time_wide_ = nullptr;
  torch::Tensor pos_narrow_, pos_wide_;  // [N, width], [N, wide_width]
  torch::nn::ModuleList narrow_ = nullptr, wide_ = nullptr;
  torch::nn::LayerNorm norm_narrow_ = nullptr, norm_ = nullptr;
};

/// The `dino` head's registry entry (world_heads/registry.h).
WorldHeadEntry dino_ddt_entry();

}  // namespace egowam::model
