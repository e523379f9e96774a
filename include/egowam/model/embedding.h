#pragma once
// Fixed embeddings shared by the heads: sinusoidal embeddings of a scalar time, Fourier
// features of coordinates, and 2D sin-cos positions of a feature map.
#include <torch/torch.h>

#include "egowam/model/dense.h"

namespace egowam::model {

/// Sinusoidal embedding of t (in [0, 1], scaled by 1000 as in DDPM/DiT): t [B] -> [B, dim].
torch::Tensor timestep_embedding(const torch::Tensor& t, int64_t dim, double max_period = 10000.0);

/// Fourier features of coordinates x [..., C]: [x, sin(2^i pi x), cos(2^i pi x)] for
/// i < frequencies -> [..., C (1 + 2 frequencies)].
torch::Tensor fourier_features(const torch::Tensor& x, int64_t frequencies);
inline int64_t fourier_width(int64_t channels, int64_t frequencies) { return channels * (1 + 2 * frequencies); }

/// 2D sin-cos position embedding of an h x w grid: [h * w, dim] (dim divisible by 4).
torch::Tensor sincos_2d(int64_t h, int64_t w, int64_t dim);

/// Sinusoidal time embedding followed by a two-layer MLP (DiT's TimestepEmbedder).
class TimeEmbedderImpl : public torch::nn::Module {
 public:
  TimeEmbedderImpl(int64_t width, int64_t frequency_dim = 256);
  /// t [B] in [0, 1] -> [B, width].
  torch::Tensor forward(const torch::Tensor& t);

 private:
  int64_t frequency_dim_;
  Dense fc1_ = nullptr, fc2_ = nullptr;
};
TORCH_MODULE(TimeEmbedder);

}  // namespace egowam::model
