#include "egowam/model/world_heads/pixel_dit.h"
#include "egowam/model/norm.h"

#include "egowam/core/config.h"
#include "egowam/model/flops.h"
#include "egowam/model/model_config.h"

namespace egowam::model {

PixelDitImpl::PixelDitImpl(const PixelDitOptions& options_) : options(options_) {
  const int64_t p = options.patch(), d = options.width();
  in_ = register_module("in", Dense(options.channels() * p * p, d));
  time_ = register_module("time", TimeEmbedder(d));
  pos_ = register_buffer("pos", sincos_2d(options.height() / p, options.width_px() / p, d));
  blocks_ = torch::nn::ModuleList();
  for (int64_t i = 0; i < options.depth(); ++i)
    blocks_->push_back(Block(BlockOptions(d, options.heads())
                                 .mlp_ratio(options.mlp_ratio())
                                 .context_width(options.context_width())
                                 .cond_width(d)));
  register_module("blocks", blocks_);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).elementwise_affine(false).eps(1e-6)));
  final_mod_ = register_module("final_mod", Dense(d, 2 * d));
  out_ = register_module("out", Dense(d, options.channels() * p * p));
}

torch::Tensor PixelDitImpl::forward(const torch::Tensor& s_tau, const torch::Tensor& tau, const torch::Tensor& future) {
  const int64_t c = options.channels(), h = options.height(), w = options.width_px(), p = options.patch();
  TORCH_CHECK(s_tau.dim() == 4 && s_tau.size(1) == c && s_tau.size(2) == h && s_tau.size(3) == w,
              "pixel head expects latents [B, ", c, ", ", h, ", ", w, "], got ", s_tau.sizes());
  const int64_t b = s_tau.size(0), gh = h / p, gw = w / p;
  // Patchify: [B, C, h, w] -> [B, gh gw, C p p].
  auto patches = s_tau.view({b, c, gh, p, gw, p}).permute({0, 2, 4, 1, 3, 5}).reshape({b, gh * gw, c * p * p});
  auto x = in_->forward(patches) + pos_.unsqueeze(0);  // [B, P, D]
  auto cond = time_->forward(tau);                     // [B, D]
  for (const auto& block : *blocks_) x = block->as<Block>()->forward(x, future, cond);
  auto mods = final_mod_->forward(torch::silu(cond)).chunk(2, -1);
  auto y = out_->forward(modulate(normed(norm_, x), mods[0], mods[1]));  // [B, P, C p p]
  // Unpatchify back to [B, C, h, w].
  return y.view({b, gh, gw, c, p, p}).permute({0, 3, 1, 4, 2, 5}).reshape({b, c, h, w});
}

std::pair<torch::Tensor, torch::Tensor> PixelDitImpl::loss(const torch::Tensor& future, const WorldTarget& target,
                                                           std::array<int64_t, 2>) {
  auto [tau, eps, s_tau] = linear_path(target.target, target.seeds);
  auto eps_hat = forward(s_tau, tau, future);
  auto per_sample = (eps_hat - eps).pow(2).flatten(1).mean(1);  // [B]
  return {per_sample, torch::ones_like(per_sample)};
}

torch::Tensor PixelDitImpl::sample(const torch::Tensor& future, const WorldTarget&, const torch::Tensor& noise,
                                   int64_t steps, std::array<int64_t, 2>) {
  return sample_noise_prediction([&](const torch::Tensor& x, const torch::Tensor& tau) { return forward(x, tau, future); },
                                 noise, steps);
}

std::vector<int64_t> PixelDitImpl::target_shape(int64_t b) const {
  return {b, options.channels(), options.height(), options.width_px()};
}

WorldTarget PixelDitImpl::random_target(int64_t b, std::array<int64_t, 2>) const {
  WorldTarget target;
  target.target = torch::randn(target_shape(b));
  return target;
}

double PixelDitImpl::flops(int64_t future_tokens, int64_t context_width) const {
  const double ww = static_cast<double>(options.width()), p = static_cast<double>(options.patch());
  const double np = static_cast<double>(options.height() * options.width_px()) / (p * p);
  const double cp = static_cast<double>(options.channels()) * p * p;
  return flops::time_embedding(ww) + flops::linear(np, cp, ww) +
         static_cast<double>(options.depth()) *
             flops::block(np, ww, options.mlp_ratio(), static_cast<double>(future_tokens),
                          static_cast<double>(context_width), 1, ww) +
         flops::linear(1, ww, 2 * ww) + flops::linear(np, ww, cp);
}

namespace {

// model.world.pixel.*: the VAE latent the head predicts.
struct PixelHeadOptions : WorldHeadOptions {
  int64_t channels = 4, height = 8, width = 8, patch = 2;
};

}  // namespace

WorldHeadEntry pixel_dit_entry() {
  WorldHeadEntry e;
  e.name = "pixel";
  e.label = "Pixel";
  e.target = "pixel";
  e.picture = WorldPicture::kDecoded;
  e.read_options = [](const Config& config, const WorldSpec& world, const std::string& s) {
    auto o = std::make_shared<PixelHeadOptions>();
    o->channels = config.get<int64_t>("model.world.pixel.channels", o->channels);
    if (config.has("model.world.pixel.size")) {
      auto size = config.get<std::vector<int64_t>>("model.world.pixel.size");
      check(size.size() == 2, s, ": config key 'model.world.pixel.size' must be [h, w]");
      o->height = size[0];
      o->width = size[1];
    }
    o->patch = config.get<int64_t>("model.world.pixel.patch", o->patch);
    check_divisible(s, "model.world.width", world.width, "4 (2D positions)", 4);
    check_positive(s, "model.world.pixel.channels", o->channels);
    check(o->patch > 0 && o->height % o->patch == 0 && o->width % o->patch == 0, s,
          ": config key 'model.world.pixel.size' = [", o->height, ", ", o->width,
          "] is not divisible by 'model.world.pixel.patch' = ", o->patch);
    return std::shared_ptr<const WorldHeadOptions>(o);
  };
  e.queries = [](const WorldSpec&) { return int64_t{0}; };
  e.make = [](const ModelConfig& config) -> std::shared_ptr<WorldHeadImpl> {
    const auto& w = config.world;
    const auto& o = world_head_options<PixelHeadOptions>(w);
    return std::make_shared<PixelDitImpl>(PixelDitOptions(o.channels, o.height, o.width, config.trunk.width)
                                              .patch(o.patch)
                                              .width(w.width)
                                              .depth(w.depth)
                                              .heads(w.heads)
                                              .mlp_ratio(w.mlp_ratio));
  };
  return e;
}

}  // namespace egowam::model
