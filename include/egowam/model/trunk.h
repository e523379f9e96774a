#pragma once
// Shared trunk: a pre-norm transformer over [stem tokens | action tokens | future tokens].
// Each token group gets its own learned position embedding; every token gets the
// embodiment's learned embedding. Action and future tokens are learned queries owned here.
#include <torch/torch.h>

#include <utility>
#include <vector>

#include "egowam/model/block.h"

namespace egowam::model {

/// Token groups of the stream, in order.
enum class TokenGroup : int { kEgo = 0, kWristLeft = 1, kWristRight = 2, kProprio = 3 };

struct TrunkOptions {
  TrunkOptions(int64_t width, int64_t depth, int64_t heads) : width_(width), depth_(depth), heads_(heads) {}
  /// Token width shared by every stem and head.
  TORCH_ARG(int64_t, width);
  /// Number of pre-norm transformer blocks.
  TORCH_ARG(int64_t, depth);
  TORCH_ARG(int64_t, heads);
  TORCH_ARG(double, mlp_ratio) = 4.0;
  TORCH_ARG(double, dropout) = 0.0;
  /// Stochastic depth rate at the last block (linear from 0). Default: 0
  TORCH_ARG(double, drop_path) = 0.0;
  /// Number of embodiments (rows of the embodiment embedding).
  TORCH_ARG(int64_t, embodiments) = 2;
  /// Tokens per image from a vision stem, per proprio stem.
  TORCH_ARG(int64_t, vision_tokens) = 16;
  TORCH_ARG(int64_t, proprio_tokens) = 2;
  TORCH_ARG(int64_t, action_tokens) = 16;
  /// 0: no future tokens (a model without a world head); the output's `future` is undefined.
  TORCH_ARG(int64_t, future_tokens) = 16;
};

/// The trunk's read-outs.
struct TrunkOutput {
  torch::Tensor action;  // [B, n_action, D]
  torch::Tensor future;  // [B, n_future, D]; undefined without future tokens
};

class TrunkImpl : public torch::nn::Module {
 public:
  explicit TrunkImpl(const TrunkOptions& options);
  /// Stem tokens per group ([B, n_g, D] each) and the embodiment id -> read-outs. seeds [B]
  /// (int64, CPU): each sample's seed for the blocks' dropout and drop-path in training
  /// (model/draws.h); undefined: the global generator.
  TrunkOutput forward(const std::vector<std::pair<TokenGroup, torch::Tensor>>& stem_tokens, int64_t embodiment,
                      const torch::Tensor& seeds = {});
  TrunkOptions options;

 private:
  torch::nn::ModuleList blocks_ = nullptr;
  torch::nn::LayerNorm norm_ = nullptr;
  torch::nn::Embedding embodiment_ = nullptr;
  std::vector<torch::Tensor> group_pos_;    // per TokenGroup: [n_g, D]
  torch::Tensor action_tokens_, future_tokens_;  // [n_action, D], [n_future, D]
  torch::Tensor action_pos_, future_pos_;
};
TORCH_MODULE(Trunk);

}  // namespace egowam::model
