#include "egowam/model/world_heads/dino_ddt.h"
#include "egowam/model/norm.h"

#include "egowam/core/config.h"
#include "egowam/model/flops.h"
#include "egowam/model/model_config.h"

namespace egowam::model {

DinoDdtImpl::DinoDdtImpl(const DinoDdtOptions& options_) : options(options_) {
  const int64_t n = options.tokens(), f = options.feature_dim(), d = options.width(), dw = options.wide_width();
  in_narrow_ = register_module("in_narrow", Dense(f, d));
  time_narrow_ = register_module("time_narrow", TimeEmbedder(d));
  pos_narrow_ = register_parameter("pos_narrow", torch::randn({n, d}) * 0.02);
  narrow_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.depth(); ++i)
    narrow_->push_back(Block(BlockOptions(d, options.heads())
                                 .mlp_ratio(options.mlp_ratio())
                                 .context_width(options.context_width())
                                 .cond_width(d)));
  register_module("narrow", narrow_);
  norm_narrow_ = register_module("norm_narrow", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-6)));
  // Wide decoder: its own view of the noisy tokens, conditioned per token on the narrow output.
  in_wide_ = register_module("in_wide", Dense(f, dw));
  time_wide_ = register_module("time_wide", TimeEmbedder(dw));
  cond_wide_ = register_module("cond_wide", Dense(d, dw));
  pos_wide_ = register_parameter("pos_wide", torch::randn({n, dw}) * 0.02);
  wide_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.wide_depth(); ++i)
    wide_->push_back(Block(BlockOptions(dw, options.wide_heads()).mlp_ratio(options.mlp_ratio()).cond_width(dw)));
  register_module("wide", wide_);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dw}).elementwise_affine(false).eps(1e-6)));
  final_mod_ = register_module("final_mod", Dense(dw, 2 * dw));
  out_ = register_module("out", Dense(dw, f));
}

torch::Tensor DinoDdtImpl::forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future) {
  TORCH_CHECK(s_tau.dim() == 3 && s_tau.size(1) == options.tokens() && s_tau.size(2) == options.feature_dim(),
              "dino head expects features [B, ", options.tokens(), ", ", options.feature_dim(), "], got ",
              s_tau.sizes());
  // Deep narrow stage: per-token conditions z [B, N, D].
  auto t_narrow = time_narrow_->forward(tau);                             // [B, D]
  auto z = in_narrow_->forward(s_tau) + pos_narrow_.unsqueeze(0);         // [B, N, D]
  for (const auto& block : *narrow_) z = block->as<Block>()->forward(z, future, t_narrow);
  z = normed(norm_narrow_, z);
  // Wide shallow decoder with per-token adaLN from z + tau.
  auto cond = cond_wide_->forward(z) + time_wide_->forward(tau).unsqueeze(1);  // [B, N, Dw]
  auto x = in_wide_->forward(s_tau) + pos_wide_.unsqueeze(0);                 // [B, N, Dw]
  for (const auto& block : *wide_) x = block->as<Block>()->forward(x, torch::Tensor(), cond);
  auto mods = final_mod_->forward(torch::silu(cond)).chunk(2, -1);            // 2 x [B, N, Dw]
  return out_->forward(modulate(normed(norm_, x), mods[0], mods[1]));        // [B, N, D_feat]
}

std::pair<torch::Tensor, torch::Tensor> DinoDdtImpl::loss(const torch::Tensor& future, const WorldTarget& target,
                                                          std::array<int64_t, 2>) {
  auto [tau, eps, s_tau] = linear_path(target.target, target.seeds);
  auto eps_hat = forward(s_tau, tau, future);
  auto per_sample = (eps_hat - eps).pow(2).mean({1, 2});  // [B]
  return {per_sample, torch::ones_like(per_sample)};
}

torch::Tensor DinoDdtImpl::sample(const torch::Tensor& future, const WorldTarget&, const torch::Tensor& noise,
                                  int64_t steps, std::array<int64_t, 2>) {
  return sample_noise_prediction([&](const torch::Tensor& x, const torch::Tensor& tau) { return forward(x, tau, future); },
                                 noise, steps);
}

std::vector<int64_t> DinoDdtImpl::target_shape(int64_t b) const { return {b, options.tokens(), options.feature_dim()}; }

WorldTarget DinoDdtImpl::random_target(int64_t b, std::array<int64_t, 2>) const {
  WorldTarget target;
  target.target = torch::randn(target_shape(b));
  return target;
}

double DinoDdtImpl::flops(int64_t future_tokens, int64_t context_width) const {
  const double ww = static_cast<double>(options.width()), nt = static_cast<double>(options.tokens());
  const double fd = static_cast<double>(options.feature_dim()), wide = static_cast<double>(options.wide_width());
  const double mlp = options.mlp_ratio();
  double f = flops::time_embedding(ww) + flops::linear(nt, fd, ww) +
             static_cast<double>(options.depth()) *
                 flops::block(nt, ww, mlp, static_cast<double>(future_tokens), static_cast<double>(context_width), 1, ww);
  f += flops::time_embedding(wide) + flops::linear(nt, ww, wide) + flops::linear(nt, fd, wide) +
       static_cast<double>(options.wide_depth()) * flops::block(nt, wide, mlp, 0, 0, nt, wide) +
       flops::linear(nt, wide, 2 * wide) + flops::linear(nt, wide, fd);
  return f;
}

namespace {

// model.world.dino.*: the patch features the head predicts and its wide decoder stage.
struct DinoHeadOptions : WorldHeadOptions {
  int64_t tokens = 16, dim = 384, wide_width = 512, wide_depth = 1, wide_heads = 8;
};

}  // namespace

WorldHeadEntry dino_ddt_entry() {
  WorldHeadEntry e;
  e.name = "dino";
  e.label = "DINO";
  e.target = "dino";
  e.picture = WorldPicture::kPca;
  e.read_options = [](const Config& config, const WorldSpec&, const std::string& s) {
    auto o = std::make_shared<DinoHeadOptions>();
    o->tokens = config.get<int64_t>("model.world.dino.tokens", o->tokens);
    o->dim = config.get<int64_t>("model.world.dino.dim", o->dim);
    o->wide_width = config.get<int64_t>("model.world.dino.wide_width", o->wide_width);
    o->wide_depth = config.get<int64_t>("model.world.dino.wide_depth", o->wide_depth);
    o->wide_heads = config.get<int64_t>("model.world.dino.wide_heads", o->wide_heads);
    check_positive(s, "model.world.dino.tokens", o->tokens);
    check_positive(s, "model.world.dino.dim", o->dim);
    check_positive(s, "model.world.dino.wide_depth", o->wide_depth);
    check_divisible(s, "model.world.dino.wide_width", o->wide_width, "model.world.dino.wide_heads", o->wide_heads);
    return std::shared_ptr<const WorldHeadOptions>(o);
  };
  e.queries = [](const WorldSpec&) { return int64_t{0}; };
  e.make = [](const ModelConfig& config) -> std::shared_ptr<WorldHeadImpl> {
    const auto& w = config.world;
    const auto& o = world_head_options<DinoHeadOptions>(w);
    return std::make_shared<DinoDdtImpl>(DinoDdtOptions(o.tokens, o.dim, config.trunk.width)
                                             .width(w.width)
                                             .depth(w.depth)
                                             .heads(w.heads)
                                             .wide_width(o.wide_width)
                                             .wide_depth(o.wide_depth)
                                             .wide_heads(o.wide_heads)
                                             .mlp_ratio(w.mlp_ratio));
  };
  return e;
}

}  // namespace egowam::model
