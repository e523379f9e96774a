// The `pixel` target kind: the VAE posterior mean (or TAEHV latent) of the future ego frame
// (targets/pixel_vae.h), cached as `latents` [V, C, h, w].
#include "egowam/targets/target_kind.h"

#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/io/safetensors.h"
#include "egowam/run/identity.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/picture.h"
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

// pixel.png: the frame at t+T next to the VAE's reconstruction.
std::vector<std::string> pixel_picture(const Config& config, const PictureInput& in) {
  const std::string weights = config.get<std::string>("targets.pixel.weights", "");
  if (weights.empty() || config.get<std::string>("targets.pixel.encoder", "vae") != "vae") {
    log_warn("targets.pixel.weights is empty (or not a pixel VAE), pixel picture skipped");
    return {};
  }
  torch::NoGradGuard no_grad;
  const CameraStream& cam = *in.camera;
  const size_t frame_bytes = static_cast<size_t>(cam.height) * cam.width * 3;
  PixelVae vae = load_pixel_vae(weights);
  auto size = config.get<std::vector<int64_t>>("targets.pixel.image_size", {64, 64});
  auto x = frame_to_tensor(cam.rgb.data() + in.t_future * frame_bytes, cam.height, cam.width, static_cast<int>(size[0]),
                           static_cast<int>(size[1])).unsqueeze(0);
  auto recon = (vae->decode(vae->latent(x * 2 - 1)) + 1) / 2;  // [1, 3, H, W]
  cv::Mat input = tensor_to_bgr(x[0], 1), output = tensor_to_bgr(recon[0], 1), a, b, both;
  cv::resize(input, a, cv::Size(cam.width * in.scale, cam.height * in.scale), 0, 0, cv::INTER_NEAREST);
  cv::resize(output, b, a.size(), 0, 0, cv::INTER_NEAREST);
  cv::hconcat(a, b, both);
  const std::string path = fs::join(in.out_dir, "pixel.png");
  write_png(path, both);
  return {path};
}

}  // namespace

TargetKind pixel_target_kind() {
  TargetKind k;
  k.name = "pixel";
  k.cache_array = "latents";
  k.needs_images = true;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<PixelComputer>(config); };
  k.encoder = "vae";
  k.weights_key = "targets.pixel.weights";
  k.picture = pixel_picture;
  return k;
}

}  // namespace egowam::targets
