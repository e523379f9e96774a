// The `dino` target kind: patch features of the future ego frame from a DINO ViT (targets/vit.h),
// cached as `features` [V, P, D].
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
#include "egowam/targets/vit.h"
#include "targets/kinds/computer_base.h"

namespace egowam::targets {
namespace {

using json = nlohmann::json;

class DinoComputer : public ComputerBase {
 public:
  explicit DinoComputer(const Config& config) : ComputerBase(config) {
    weights_ = config.get<std::string>("targets.dino.weights", "");
    if (weights_.empty())
      fail(config.source(), ": targets.dino.weights is empty; train one with `egowam pretrain-dino` or point it at HF "
           "Dinov2 safetensors");
    vit_ = load_vit(weights_, config.get<int64_t>("targets.dino.heads", 6));
    size_ = config_size(config, "targets.dino.image_size", {56, 56});
    check(size_[0] % vit_->options.patch() == 0 && size_[1] % vit_->options.patch() == 0, config.source(),
          ": targets.dino.image_size [", size_[0], ", ", size_[1], "] is not a multiple of the patch size ",
          vit_->options.patch());
    hash_ = run::file_hash(weights_);
  }
  std::string kind() const override { return "dino"; }
  json version_fields() const override {
    return {{"encoder_hash", hash_}, {"image_size", size_}};
  }
  EpisodeTargets compute(const Episode& episode, const std::string& source) override {
    EpisodeTargets out;
    out.kind = kind();
    timesteps(episode, out);
    int64_t gh = 0, gw = 0;
    auto features = encode_future_frames(episode, out.t_future, size_, source, [&](const torch::Tensor& x) {
      auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
      auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
      VitOutput o = vit_->forward_features((x - mean) / std);
      gh = o.grid_h, gw = o.grid_w;
      return o.patches;  // [B, P, D]
    });
    out.arrays["features"] = to_array(features);
    out.attributes["grid"] = "[" + std::to_string(gh) + ", " + std::to_string(gw) + "]";
    return out;
  }
  Vit& vit() { return vit_; }

 private:
  std::string weights_, hash_;
  std::vector<int64_t> size_;
  Vit vit_ = nullptr;
};

// dino_pca.png: the frame at t+T next to its patch features projected onto their first three
// principal components as RGB.
std::vector<std::string> dino_picture(const Config& config, const PictureInput& in) {
  const std::string weights = config.get<std::string>("targets.dino.weights", "");
  if (weights.empty()) {
    log_warn("targets.dino.weights is empty, DINO picture skipped");
    return {};
  }
  torch::NoGradGuard no_grad;
  const CameraStream& cam = *in.camera;
  const size_t frame_bytes = static_cast<size_t>(cam.height) * cam.width * 3;
  Vit vit = load_vit(weights, config.get<int64_t>("targets.dino.heads", 6));
  auto size = config.get<std::vector<int64_t>>("targets.dino.image_size", {56, 56});
  auto x = frame_to_tensor(cam.rgb.data() + in.t_future * frame_bytes, cam.height, cam.width, static_cast<int>(size[0]),
                           static_cast<int>(size[1])).unsqueeze(0);  // [1, 3, H, W]
  auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1});
  auto std = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1});
  VitOutput o = vit->forward_features((x - mean) / std);
  auto f = o.patches[0];                         // [P, D]
  auto rgb = pca_rgb(f, f, o.grid_h, o.grid_w);  // [3, Gh, Gw]
  cv::Mat pca = tensor_to_bgr(rgb, 1), pca_big, both;
  cv::resize(pca, pca_big, cv::Size(cam.width * in.scale, cam.height * in.scale), 0, 0, cv::INTER_NEAREST);
  cv::hconcat(frame_bgr(cam, in.t_future, in.scale), pca_big, both);
  const std::string path = fs::join(in.out_dir, "dino_pca.png");
  write_png(path, both);
  return {path};
}

}  // namespace

TargetKind dino_target_kind() {
  TargetKind k;
  k.name = "dino";
  k.cache_array = "features";
  k.needs_images = true;
  k.computer = [](const Config& config) -> std::unique_ptr<TargetComputer> { return std::make_unique<DinoComputer>(config); };
  k.encoder = "dino";
  k.weights_key = "targets.dino.weights";
  k.picture = dino_picture;
  return k;
}

}  // namespace egowam::targets
