#include "egowam/model/world_heads/flow3d.h"
#include "egowam/model/norm.h"

#include "egowam/core/config.h"
#include "egowam/model/flops.h"
#include "egowam/model/model_config.h"

namespace egowam::model {
namespace {

// Pixel coordinates [B, M, 2] (u, v) -> [0, 1] by the ego image size (h, w).
torch::Tensor unit_uv(const torch::Tensor& uv, std::array<int64_t, 2> image_hw) {
  TORCH_CHECK(uv.defined() && uv.dim() == 3 && uv.size(2) == 2, "flow3d head needs query_uv [B, M, 2], got ",
              uv.defined() ? uv.sizes() : torch::IntArrayRef{});
  auto scale = torch::tensor({1.0f / static_cast<float>(image_hw[1]), 1.0f / static_cast<float>(image_hw[0])},
                             uv.options().dtype(torch::kFloat));
  return uv.to(torch::kFloat) * scale;
}

}  // namespace

Flow3dImpl::Flow3dImpl(const Flow3dOptions& options_) : options(options_) {
  const int64_t d = options.width(), f = options.frequencies();
  in_flow_ = register_module("in_flow", Dense(options.dims(), d));
  in_uv_ = register_module("in_uv", Dense(fourier_width(2, f), d));
  in_xyz_ = register_module("in_xyz", Dense(fourier_width(3, f), d));
  no_xyz_ = register_parameter("no_xyz", torch::randn({d}) * 0.02);
  time_ = register_module("time", TimeEmbedder(d));
  blocks_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.depth(); ++i)
    blocks_->push_back(Block(BlockOptions(d, options.heads())
                                 .mlp_ratio(options.mlp_ratio())
                                 .context_width(options.context_width())
                                 .cond_width(d)));
  register_module("blocks", blocks_);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-6)));
  out_ = register_module("out", Dense(d, options.dims()));
}

torch::Tensor Flow3dImpl::forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future,
                                  const torch::Tensor& uv_unit, const torch::Tensor& xyz) {
  TORCH_CHECK(s_tau.dim() == 3 && s_tau.size(2) == options.dims(), "flow head expects [B, M, ", options.dims(), "], got ",
              s_tau.sizes());
  TORCH_CHECK(uv_unit.size(0) == s_tau.size(0) && uv_unit.size(1) == s_tau.size(1), "flow3d query_uv ",
              uv_unit.sizes(), " does not match flow ", s_tau.sizes());
  // Query tokens: noisy flow + where the point is (pixel, and 3D at t when known).
  auto x = in_flow_->forward(s_tau) + in_uv_->forward(fourier_features(uv_unit, options.frequencies()));  // [B, M, D]
  if (xyz.defined()) {
    TORCH_CHECK(xyz.dim() == 3 && xyz.size(0) == s_tau.size(0) && xyz.size(1) == s_tau.size(1) && xyz.size(2) == 3,
                "flow head query_xyz must be [B, M, 3] with B, M of ", s_tau.sizes(), ", got ", xyz.sizes());
    x = x + in_xyz_->forward(fourier_features(xyz, options.frequencies()));
  } else {
    x = x + no_xyz_.view({1, 1, -1});
  }
  auto cond = time_->forward(tau);  // [B, D]
  for (const auto& block : *blocks_) x = block->as<Block>()->forward(x, future, cond);
  return out_->forward(normed(norm_, x));  // [B, M, 3]
}

std::pair<torch::Tensor, torch::Tensor> Flow3dImpl::loss(const torch::Tensor& future, const WorldTarget& target,
                                                         std::array<int64_t, 2> image_hw) {
  auto s = target.target * options.scale();  // [B, M, 3]
  auto [tau, eps, s_tau] = linear_path(s, target.seeds);
  auto u = forward(s_tau, tau, future, unit_uv(target.query_uv, image_hw), target.query_xyz);
  auto err = (u - (s - eps)).pow(2).mean(2);  // [B, M]
  auto mask = target.point_mask.defined() ? target.point_mask.to(err.dtype()) : torch::ones_like(err);  // [B, M]
  auto known = mask.sum(1);                                                                               // [B]
  auto per_sample = (err * mask).sum(1) / known.clamp_min(1.0);                                           // [B]
  return {per_sample, (known > 0).to(err.dtype())};
}

torch::Tensor Flow3dImpl::sample(const torch::Tensor& future, const WorldTarget& condition, const torch::Tensor& noise,
                                 int64_t steps, std::array<int64_t, 2> image_hw) {
  TORCH_CHECK(steps > 0, "flow3d sampler needs at least one step, got ", steps);
  auto uv = unit_uv(condition.query_uv, image_hw);
  auto x = noise;  // [B, M, 3] at tau = 0
  const double dt = 1.0 / static_cast<double>(steps);
  for (int64_t i = 0; i < steps; ++i) {
    auto tau = torch::full({x.size(0)}, static_cast<double>(i) * dt, x.options());
    x = x + dt * forward(x, tau, future, uv, condition.query_xyz);
  }
  return x / options.scale();
}

WorldTarget Flow3dImpl::random_target(int64_t b, std::array<int64_t, 2> image_hw) const {
  const int64_t m = options.points();
  WorldTarget target;
  target.target = torch::randn({b, m, options.dims()}) * 0.05;  // metres (flow3d)
  auto uv = torch::rand({b, m, 2});
  uv.select(2, 0).mul_(static_cast<double>(image_hw[1]));  // u over the width
  uv.select(2, 1).mul_(static_cast<double>(image_hw[0]));  // v over the height
  target.query_uv = uv;
  target.query_xyz = torch::randn({b, m, 3});
  return target;
}

double Flow3dImpl::flops(int64_t future_tokens, int64_t context_width) const {
  const double ww = static_cast<double>(options.width()), q = static_cast<double>(options.points());
  const double fw = static_cast<double>(1 + 2 * options.frequencies());
  const double dims = static_cast<double>(options.dims());
  return flops::time_embedding(ww) + flops::linear(q, dims, ww) + flops::linear(q, 2 * fw, ww) +
         flops::linear(q, 3 * fw, ww) +
         static_cast<double>(options.depth()) *
             flops::block(q, ww, options.mlp_ratio(), static_cast<double>(future_tokens),
                          static_cast<double>(context_width), 1, ww) +
         flops::linear(q, ww, dims);
}

namespace {

// model.world.<head>.*: query points per sample, Fourier frequencies, the values' scale.
struct FlowHeadOptions : WorldHeadOptions {
  int64_t points = 64, frequencies = 6;
  double scale = 1.0;
};

}  // namespace

WorldHeadEntry flow_head_entry(const FlowHeadSpec& spec) {
  WorldHeadEntry e;
  e.name = spec.name;
  e.label = spec.label;
  e.target = spec.target;
  e.picture = WorldPicture::kFlow;
  e.read_options = [spec](const Config& config, const WorldSpec&, const std::string& s) {
    const std::string key = "model.world." + spec.name + ".";
    auto o = std::make_shared<FlowHeadOptions>();
    o->scale = spec.scale;
    o->points = config.get<int64_t>(key + "points", o->points);
    o->frequencies = config.get<int64_t>(key + "frequencies", o->frequencies);
    o->scale = config.get<double>(key + "scale", o->scale);
    check_positive(s, key + "points", o->points);
    check_positive(s, key + "frequencies", o->frequencies);
    check(o->scale > 0, s, ": config key '", key, "scale' = ", o->scale, " must be positive");
    return std::shared_ptr<const WorldHeadOptions>(o);
  };
  e.queries = [](const WorldSpec& w) { return world_head_options<FlowHeadOptions>(w).points; };
  e.make = [dims = spec.dims](const ModelConfig& config) -> std::shared_ptr<WorldHeadImpl> {
    const auto& w = config.world;
    const auto& o = world_head_options<FlowHeadOptions>(w);
    return std::make_shared<Flow3dImpl>(Flow3dOptions(o.points, config.trunk.width)
                                            .width(w.width)
                                            .depth(w.depth)
                                            .heads(w.heads)
                                            .mlp_ratio(w.mlp_ratio)
                                            .frequencies(o.frequencies)
                                            .scale(o.scale)
                                            .dims(dims));
  };
  return e;
}

WorldHeadEntry flow3d_entry() { return flow_head_entry({"flow3d", "3D-Flow", "flow3d", 3, 1.0}); }

}  // namespace egowam::model
