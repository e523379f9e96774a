// The `pixel` target kind: the VAE posterior mean (or TAEHV latent) of the future ego frame
// (targets/pixel_vae.h), cached as `latents` [V, C, h, w].
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/io/safetensors.h"
#include "egowam/run/identity.h"
#include "egowam/targets/pixel_vae.h"
#include "targets/kinds/computer_base.h"

namespace egowam::targets {
namespace {

using json = nlohmann::json;

class PixelComputer : public ComputerBase {
 public:
  explicit PixelComputer(const Config& config) : ComputerBase(config) {
    weights_ = config.get<std::string>("targets.pixel.weights", "");
    if (weights_.empty())
      fail(config.source(), ": targets.pixel.weights is empty; train one with `egowam pretrain-vae` or give TAEHV "
           "safetensors with targets.pixel.encoder=taehv");
    encoder_ = config.get<std::string>("targets.pixel.encoder", "vae");
    if (encoder_ == "vae") vae_ = load_pixel_vae(weights_);
    else if (encoder_ == "taehv") taehv_ = load_taehv(weights_);
    else fail(config.source(), ": targets.pixel.encoder = '", encoder_, "' (expected vae or taehv)");
    size_ = config_size(config, "targets.pixel.image_size", {64, 64});
    check(size_[0] % 8 == 0 && size_[1] % 8 == 0, config.source(), ": targets.pixel.image_size must be multiples of 8");
    hash_ = run::file_hash(weights_);
  }
  std::string kind() const override { return "pixel"; }
  json version_fields() const override {
    return {{"encoder_hash", hash_}, {"encoder", encoder_}, {"image_size", size_}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    auto latents = encode_future_frames(episode, out.t_future, size_, source, [&](const torch::Tensor& x) {
      if (vae_) return vae_->latent(x * 2.0 - 1.0);  // [B, C, h, w]
      // TAEHV is a video codec: a still frame repeated over 4 frames gives one latent frame.
      return taehv_->encode_video(x.unsqueeze(1).expand({x.size(0), 4, 3, x.size(2), x.size(3)})).select(1, 0);
    });
    out.arrays["latents"] = to_array(latents);
    return out;
  }

 private:
  std::string weights_, hash_, encoder_;
  std::vector<int64_t> size_;
  PixelVae vae_ = nullptr;
  Taehv taehv_ = nullptr;
};

}  // namespace

TargetKind pixel_target_kind() {
  TargetKind k;
  k.name = "pixel";
  k.cache_array = "latents";
  k.needs_images = true;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<PixelComputer>(config); };
  return k;
}

}  // namespace egowam::targets
