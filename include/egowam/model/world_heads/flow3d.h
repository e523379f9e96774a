#pragma once
// `flow3d`: a decoder over query points whose blocks alternate self-attention among the
// queries with cross-attention to the trunk's future tokens (paper Sec. 4.2). Each query is
// conditioned on its pixel coordinates at t (and its 3D position at t, camera frame, when
// known) through Fourier features; the head regresses the velocity of the linear path,
// L = |u_psi(s^tau, tau, z, q) - (s_q - eps_q)|^2, over the known points of each sample.
// Targets are camera-stabilised flow in metres, multiplied by `scale` before the path.
#include <torch/torch.h>

#include "egowam/model/block.h"
#include "egowam/model/dense.h"
#include "egowam/model/embedding.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {

struct Flow3dOptions {
  Flow3dOptions(int64_t points, int64_t context_width) : points_(points), context_width_(context_width) {}
  /// Query points M per sample (the target shape's M; batches may use another M).
  TORCH_ARG(int64_t, points);
  /// Width of the trunk's future tokens.
  TORCH_ARG(int64_t, context_width);
  TORCH_ARG(int64_t, width) = 128;
  TORCH_ARG(int64_t, depth) = 2;
  TORCH_ARG(int64_t, heads) = 4;
  TORCH_ARG(double, mlp_ratio) = 4.0;
  /// Fourier frequencies for query coordinates. Default: 6
  TORCH_ARG(int64_t, frequencies) = 6;
  /// Multiplier on flow (metres) before the path, to make it roughly unit scale. Default: 1
  TORCH_ARG(double, scale) = 1.0;
  /// Values per query point (3: 3D flow; another point-query target, e.g. 2: image-plane flow).
  TORCH_ARG(int64_t, dims) = 3;
};

class Flow3dImpl : public WorldHeadImpl {
 public:
  explicit Flow3dImpl(const Flow3dOptions& options);
  /// Velocity: s_tau [B, M, dims] (scaled), tau [B], future [B, n_f, Dc], uv [B, M, 2] in
  /// [0, 1], xyz [B, M, 3] or undefined -> u [B, M, dims].
  torch::Tensor forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future,
                        const torch::Tensor& uv_unit, const torch::Tensor& xyz);
  std::pair<torch::Tensor, torch::Tensor> loss(const torch::Tensor& future, const WorldTarget& target,
                                               std::array<int64_t, 2> image_hw) override;
  /// Euler integration tau: 0 -> 1 of the velocity; returns flow in metres [B, M, 3].
  torch::Tensor sample(const torch::Tensor& future, const WorldTarget& condition, const torch::Tensor& noise,
                       int64_t steps, std::array<int64_t, 2> image_hw) override;
  std::vector<int64_t> target_shape(int64_t b) const override { return {b, options.points(), options.dims()}; }
  WorldTarget random_target(int64_t b, std::array<int64_t, 2> image_hw) const override;
  double flops(int64_t future_tokens, int64_t context_width) const override;
  Flow3dOptions options;

 private:
  Dense in_flow_ = nullptr, in_uv_ = nullptr, in_xyz_ = nullptr, out_ = nullptr;
  torch::Tensor no_xyz_;  // [width]: stands in for an unknown 3D position
  TimeEmbedder time_ = nullptr;
  torch::nn::ModuleList blocks_ = nullptr;
  torch::nn::LayerNorm norm_ = nullptr;
};

/// A flow head over a point-query target kind: `dims` values per query point, options under
/// model.world.<name>.{points, frequencies, scale} (scale's default `scale`).
struct FlowHeadSpec {
  std::string name, label, target;
  int64_t dims = 3;
  double scale = 1.0;
};
WorldHeadEntry flow_head_entry(const FlowHeadSpec& spec);

/// The `flow3d` head's registry entry (world_heads/registry.h): flow_head_entry over `flow3d`.
WorldHeadEntry flow3d_entry();

}  // namespace egowam::model
