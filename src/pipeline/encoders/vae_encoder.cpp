// The `vae` encoder: the pixel VAE (photometric reconstruction + KL, targets/pixel_vae.h)
// trained on a dataset's ego frames; the `pixel` target kind reads its latents.
#include <torch/torch.h>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/core/schedule.h"
#include "egowam/io/safetensors.h"
#include "egowam/io/state_dict.h"
#include "egowam/pipeline/pretrain.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/pixel_vae.h"
#include "pipeline/encoders/encoder_base.h"

namespace egowam::pipeline {

PretrainReport pretrain_vae(const Config& config, const std::vector<std::string>& dataset_dirs,
                            const std::string& out_path) {
  const Config c = config.sub("targets.pretrain_vae");
  const std::string src = config.source() + ": targets.pretrain_vae";
  const int size = c.get<int>("image_size", 64);
  const int64_t steps = c.get<int64_t>("steps", 300), batch = c.get<int64_t>("batch", 16);
  const double lr = c.get<double>("lr", 1e-3), kl_weight = c.get<double>("kl_weight", 1e-3);
  check(size % 8 == 0 && size > 0, src, ".image_size = ", size, " must be a positive multiple of 8");
  check(steps > 0 && batch > 0, src, ": steps = ", steps, " and batch = ", batch, " must be positive");
  seed_torch(derive_seed(c.get<uint64_t>("seed", 0), "pretrain-vae"));

  torch::Tensor frames = targets::load_ego_frames(dataset_dirs, size, c.get<int64_t>("max_frames", 2000),
                                         c.get<int>("frame_stride", 1));  // [F, 3, S, S] in [0, 1]
  log_info("pretrain-vae: ", frames.size(0), " ego frames at ", size, "x", size);
  targets::PixelVaeOptions opt;
  opt.base_channels(c.get<int64_t>("base_channels", 32)).latent_channels(c.get<int64_t>("latent_channels", 8));
  targets::PixelVae vae(opt);
  guard_convolution_gradients();
  torch::optim::Adam optimizer(vae->parameters(), torch::optim::AdamOptions(lr));

  PretrainReport report;
  report.weights_path = out_path;
  Progress progress("pretrain-vae", steps, "step");
  for (int64_t step = 0; step < steps; ++step) {
    auto index = torch::randint(frames.size(0), {batch}, torch::kLong);
    auto images = frames.index_select(0, index) * 2.0 - 1.0;  // [B, 3, S, S] in [-1, 1]
    targets::VaeLoss loss = targets::vae_loss(vae, images, kl_weight);
    optimizer.zero_grad();
    loss.total.backward();
    optimizer.step();
    report.losses.push_back(loss.total.item<double>());
    progress.tick(1, "loss " + format_loss(report.losses.back()) + " rec " + format_loss(loss.reconstruction.item<double>()) +
                         " kl " + format_loss(loss.kl.item<double>()));
  }
  progress.finish();
  vae->eval();
  auto meta = targets::vae_metadata(opt);
  meta["image_size"] = std::to_string(size);
  io::save_safetensors(out_path, io::module_state(*vae), meta);
  save_config_beside(config, out_path);
  log_info("pretrain-vae: loss ", format_loss(report.first_loss()), " -> ", format_loss(report.last_loss()), "; wrote ", out_path);
  return report;
}

Encoder vae_encoder() {
  Encoder e;
  e.name = "vae";
  e.options = "targets.pretrain_vae";
  e.help = "train the pixel VAE (KL-regularised, 8x downsampling) on a dataset's ego frames";
  e.pretrain = pretrain_vae;
  return e;
}

}  // namespace egowam::pipeline
