#pragma once
// `pixel`: a DiT over patches of the future ego frame's VAE latent [B, C, h, w] (paper
// Sec. 4.2, VACE-style without text: adaLN from tau, cross-attention to the trunk's future
// tokens). Noise prediction: L = |eps - eps_psi(s^tau, tau, z)|^2. `model.world.init_from`
// starts it from a saved head (Pixel-PT).
#include <torch/torch.h>

#include "egowam/model/block.h"
#include "egowam/model/dense.h"
#include "egowam/model/embedding.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {

struct PixelDitOptions {
  PixelDitOptions(int64_t channels, int64_t height, int64_t width_px, int64_t context_width)
      : channels_(channels), height_(height), width_px_(width_px), context_width_(context_width) {}
  /// Latent channels C (4 for SD-style VAEs, 16 for Wan's).
  TORCH_ARG(int64_t, channels);
  /// Latent height h and width w.
  TORCH_ARG(int64_t, height);
  TORCH_ARG(int64_t, width_px);
  /// Width of the trunk's future tokens.
  TORCH_ARG(int64_t, context_width);
  /// Patch size over the latent. Default: 2
  TORCH_ARG(int64_t, patch) = 2;
  /// DiT width, depth, heads.
  TORCH_ARG(int64_t, width) = 128;
  TORCH_ARG(int64_t, depth) = 2;
  TORCH_ARG(int64_t, heads) = 4;
  TORCH_ARG(double, mlp_ratio) = 4.0;
};

class PixelDitImpl : public WorldHeadImpl {
 public:
  explicit PixelDitImpl(const PixelDitOptions& options);
  /// Noise prediction: s_tau [B, C, h, w], tau [B], future [B, n_f, Dc] -> eps_hat [B, C, h, w].
  torch::Tensor forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future);
  std::pair<torch::Tensor, torch::Tensor> loss(const torch::Tensor& future, const WorldTarget& target,
                                               std::array<int64_t, 2> image_hw) override;
  torch::Tensor sample(const torch::Tensor& future, const WorldTarget& condition, const torch::Tensor& noise,
                       int64_t steps, std::array<int64_t, 2> image_hw) override;
  std::vector<int64_t> target_shape(int64_t b) const override;
  WorldTarget random_target(int64_t b, std::array<int64_t, 2> image_hw) const override;
  double flops(int64_t future_tokens, int64_t context_width) const override;
  PixelDitOptions options;

 private:
  Dense in_ = nullptr, out_ = nullptr, final_mod_ = nullptr;
  TimeEmbedder time_ = nullptr;
  torch::Tensor pos_;  // [patches, width]
  torch::nn::ModuleList blocks_ = nullptr;
  torch::nn::LayerNorm norm_ = nullptr;
};

/// The `pixel` head's registry entry (world_heads/registry.h).
WorldHeadEntry pixel_dit_entry();

}  // namespace egowam::model
