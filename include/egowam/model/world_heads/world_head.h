#pragma once
// The module every world head implements (its registry entry, world_heads/registry.h, says
// the rest): a per-sample training loss from the trunk's future tokens and a target, a
// sampler for visualisation, random targets for tests and benches, and its FLOPs. All heads use the linear
// path s^tau = (1 - tau) eps + tau s (tau = 1: clean target, the paper's Sec. 4.2 notation),
// with tau ~ U(0, 1) during training.
#include <torch/torch.h>

#include <array>
#include <functional>
#include <tuple>
#include <utility>
#include <vector>

#include "egowam/model/batch.h"

namespace egowam::model {

class WorldHeadImpl : public torch::nn::Module {
 public:
  ~WorldHeadImpl() override = default;
  /// Per-sample loss [B] and weight [B] (0 where a sample has nothing to learn from, e.g.
  /// no known point); `future` [B, n_f, D]; `image_hw` the ego image size.
  virtual std::pair<torch::Tensor, torch::Tensor> loss(const torch::Tensor& future, const WorldTarget& target,
                                                       std::array<int64_t, 2> image_hw) = 0;
  /// Draws s from noise `noise` (shape of a target) in `steps` steps, conditioned on
  /// `future` (and the query points in `condition` for flow3d).
  virtual torch::Tensor sample(const torch::Tensor& future, const WorldTarget& condition, const torch::Tensor& noise,
                               int64_t steps, std::array<int64_t, 2> image_hw) = 0;
  /// A target's shape for a batch of b samples (flow3d: b x M x 3 with the configured M).
  virtual std::vector<int64_t> target_shape(int64_t b) const = 0;
  /// A random target of b samples with the conditioning the head reads (query points for
  /// flow3d), for tests and benches; images of size image_hw.
  virtual WorldTarget random_target(int64_t b, std::array<int64_t, 2> image_hw) const = 0;
  /// Forward FLOPs of one sample's loss evaluation given n_f future tokens of width
  /// context_width (model/flops.h).
  virtual double flops(int64_t future_tokens, int64_t context_width) const = 0;
};

/// Deterministic sampler for a noise-predicting head on the linear path: at each step
/// the clean estimate s_hat = (x - (1 - tau) eps_hat) / tau is moved to the next tau
/// (DDIM with eta = 0). `predict_eps(x, tau [B])` -> eps_hat.
torch::Tensor sample_noise_prediction(const std::function<torch::Tensor(const torch::Tensor&, const torch::Tensor&)>& predict_eps,
                                      const torch::Tensor& noise, int64_t steps);

/// Uniform tau [B] in [0, 1) and the matching noisy target; returns {tau, eps, s_tau}. With
/// `seeds` [B] (int64, WorldTarget::seeds) sample b's tau and eps come from a generator seeded
/// with seeds[b] (so a batch split across ranks draws what the whole batch would); else from
/// the global generator.
std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> linear_path(const torch::Tensor& target,
                                                                   const torch::Tensor& seeds = {});

}  // namespace egowam::model
