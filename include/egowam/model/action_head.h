#pragma once
// Flow-matching action head: a decoder over the noisy action chunk whose blocks alternate
// self-attention over the chunk with cross-attention to the trunk's action-token outputs,
// with a sinusoidal embedding of the noise fraction tau added along the hidden dimension.
//
// Time convention (the predecessor code's and pi0's): tau is the NOISE fraction,
//   x_tau = tau * eps + (1 - tau) * a,   tau = 1: pure noise, tau = 0: the clean chunk,
//   velocity v = d x_tau / d tau = eps - a (regressed with an MSE loss),
//   tau ~ Beta(1.5, 1) scaled into [tau_min, 1] (more weight on noisy tau).
// The paper (Sec. 4.1) writes the same path mirrored: a^{tau_p} = (1 - tau_p) eps + tau_p a
// with tau_p = 1 - tau, so its velocity is a - eps = -v. Inference integrates from noise
// at tau = 1 to tau = 0 with N Euler steps: x <- x - (1/N) v(x, tau).
#include <torch/torch.h>

#include "egowam/model/block.h"
#include "egowam/model/dense.h"
#include "egowam/model/embedding.h"

namespace egowam::model {

struct ActionHeadOptions {
  ActionHeadOptions(int64_t action_dim, int64_t chunk, int64_t width, int64_t context_width)
      : action_dim_(action_dim), chunk_(chunk), width_(width), context_width_(context_width) {}
  /// d_a (14 or 20).
  TORCH_ARG(int64_t, action_dim);
  /// k, steps per chunk.
  TORCH_ARG(int64_t, chunk);
  /// Hidden width of the decoder.
  TORCH_ARG(int64_t, width);
  /// Width of the trunk's action tokens.
  TORCH_ARG(int64_t, context_width);
  /// Decoder blocks (self-attention, cross-attention, MLP). Default: 2
  TORCH_ARG(int64_t, depth) = 2;
  TORCH_ARG(int64_t, heads) = 4;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  /// Lower end of tau's range. Default: 0.001
  TORCH_ARG(double, tau_min) = 0.001;
};

class ActionHeadImpl : public torch::nn::Module {
 public:
  explicit ActionHeadImpl(const ActionHeadOptions& options);
  /// Velocity v(x_tau, tau | context): x_tau [B, k, d_a], tau [B], context [B, n_a, Dc] -> [B, k, d_a].
  torch::Tensor forward(const torch::Tensor& x_tau, const torch::Tensor& tau, const torch::Tensor& context);
  /// The same with each block's cross-attention keys and values over the context precomputed
  /// (keys_values): what stays fixed across the Euler steps of sample().
  torch::Tensor forward(const torch::Tensor& x_tau, const torch::Tensor& tau, const std::vector<KeysValues>& context);
  std::vector<KeysValues> keys_values(const torch::Tensor& context);
  /// Per-sample flow-matching loss [B] for clean chunks [B, k, d_a]: the mean squared velocity
  /// error over the k * d_a elements, masked ones (`mask` [B, d_a], 0 = not supervised;
  /// undefined: none) counting 0, so every supervised element of every sample has the same
  /// weight. tau comes from `u` [B] ~ U(0, 1) and the noise is `eps` [B, k, d_a]; undefined
  /// ones are drawn from the global generator.
  torch::Tensor loss(const torch::Tensor& actions, const torch::Tensor& context, const torch::Tensor& mask = {},
                     const torch::Tensor& u = {}, const torch::Tensor& eps = {});
  /// Euler integration from `noise` [B, k, d_a] at tau = 1 to tau = 0 in `steps` steps (the
  /// blocks' keys and values over the context computed once).
  torch::Tensor sample(const torch::Tensor& context, const torch::Tensor& noise, int64_t steps);
  ActionHeadOptions options;

 private:
  Dense in_ = nullptr, out_ = nullptr;
  TimeEmbedder time_ = nullptr;
  torch::Tensor pos_;  // [k, width]
  torch::nn::ModuleList blocks_ = nullptr;
  torch::nn::LayerNorm norm_ = nullptr;
};
TORCH_MODULE(ActionHead);

/// tau ~ Beta(1.5, 1) scaled into [tau_min, 1]: [n]. Beta(1.5, 1) has CDF F(x) = x^1.5, so
/// x = U^(1/1.5) with U ~ U(0, 1) is an exact sample (inverse-CDF method).
torch::Tensor sample_beta_tau(int64_t n, double tau_min, const torch::TensorOptions& options);

}  // namespace egowam::model
