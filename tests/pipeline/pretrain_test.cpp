#include "egowam/pipeline/pretrain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/data/synthetic.h"
#include "egowam/targets/frames.h"
#include "egowam/targets/pixel_vae.h"
#include "egowam/targets/vit.h"

namespace egowam::pipeline {
namespace {

// Synthetic episodes of 16 frames of size x size, ego camera only.
data::SyntheticOptions square_frames(int size) {
  data::SyntheticOptions opt;
  opt.length = 16;
  opt.height = size;
  opt.width = size;
  opt.wrist_cameras = false;
  return opt;
}

std::string tiny_dataset() {
  static const std::string dir = [] {
    const auto d = (std::filesystem::temp_directory_path() / "egowam_pretrain_test_ds").string();
    std::filesystem::remove_all(d);
    data::write_synthetic_dataset(d, 2, 2, 7, square_frames(32), true);
    return d;
  }();
  return dir;
}

// The encoders train on every dataset of the study: capped frame sets are spread over all of
// them, not the first dataset's first frames.
TEST(Pretrain, CappedFramesComeFromEveryDataset) {
  const auto root = std::filesystem::temp_directory_path() / "egowam_pretrain_frames";
  std::filesystem::remove_all(root);
  const data::SyntheticOptions opt = square_frames(16);
  const std::string a = (root / "a").string(), b = (root / "b").string();
  data::write_synthetic_dataset(a, 3, 0, 1, opt, true);
  data::write_synthetic_dataset(b, 0, 3, 2, opt, true);
  const torch::Tensor all_b = targets::load_ego_frames({b}, 16, 1000);  // [48, 3, 16, 16]
  const torch::Tensor capped = targets::load_ego_frames({a, b}, 16, 24);
  ASSERT_EQ(capped.size(0), 24);
  int64_t from_b = 0;
  for (int64_t i = 0; i < capped.size(0); ++i)
    if ((all_b - capped[i]).abs().flatten(1).sum(1).min().item<double>() == 0) ++from_b;
  EXPECT_EQ(from_b, 12);  // 96 candidates, every 4th: half from each dataset
  std::filesystem::remove_all(root);
}

TEST(Pretrain, VaeReconstructionLossDrops) {
  Config config = Config::from_string(R"(
targets:
  pretrain_vae: {base_channels: 8, latent_channels: 4, image_size: 32, steps: 80, batch: 8, lr: 3.0e-3,
                 kl_weight: 1.0e-3, seed: 0}
)", "test");
  const auto out = (std::filesystem::temp_directory_path() / "egowam_pretrain_vae.safetensors").string();
  PretrainReport report = pretrain_vae(config, {tiny_dataset()}, out);
  ASSERT_EQ(report.losses.size(), 80u);
  EXPECT_LT(report.last_loss(), 0.6 * report.first_loss()) << report.first_loss() << " -> " << report.last_loss();
  EXPECT_TRUE(fs::exists(out + ".yaml"));
  targets::PixelVae vae = targets::load_pixel_vae(out);
  torch::NoGradGuard no_grad;
  EXPECT_EQ(vae->latent(torch::zeros({1, 3, 32, 32})).sizes(), (std::vector<int64_t>{1, 4, 4, 4}));
}

TEST(Pretrain, DinoSelfDistillationLossDropsAndWritesALoadableViT) {
  Config config = Config::from_string(R"(
targets:
  pretrain_dino: {dim: 32, depth: 2, heads: 2, mlp_dim: 64, patch: 8, head_hidden: 64, head_bottleneck: 32,
                  out_dim: 64, global_size: 32, local_size: 16, local_crops: 2, steps: 80, batch: 8, lr: 2.0e-3,
                  ema: 0.9, seed: 0}
)", "test");
  const auto out = (std::filesystem::temp_directory_path() / "egowam_pretrain_dino.safetensors").string();
  PretrainReport report = pretrain_dino(config, {tiny_dataset()}, out);
  ASSERT_EQ(report.losses.size(), 80u);
  EXPECT_LT(report.last_loss(), 0.8 * report.first_loss()) << report.first_loss() << " -> " << report.last_loss();
  // Neither collapse: the teacher is sharp per image yet spreads its images over prototypes.
  ASSERT_EQ(report.teacher_entropy.size(), 80u);
  EXPECT_EQ(report.collapse(), "") << "entropy " << report.teacher_entropy.back() << ", of the batch mean "
                                   << report.teacher_batch_entropy.back();
  targets::Vit vit = targets::load_vit(out);
  EXPECT_EQ(vit->options.heads(), 2);
  EXPECT_EQ(vit->options.pos_grid(), 4);
  torch::NoGradGuard no_grad;
  targets::VitOutput o = vit->forward_features(torch::zeros({1, 3, 32, 48}));
  EXPECT_EQ(o.patches.sizes(), (std::vector<int64_t>{1, 24, 32}));
}

// The collapse verdict reads the last 10 % of steps against ln K (uniform) and ln 2 (one-hot).
TEST(Pretrain, CollapseIsJudgedFromTheTeachersEntropies) {
  PretrainReport r;
  r.prototypes = 512;
  const double ln_k = std::log(512.0);
  auto fill = [&](double early, double late, double early_batch, double late_batch) {
    r.teacher_entropy.assign(90, early);
    r.teacher_batch_entropy.assign(90, early_batch);
    r.teacher_entropy.insert(r.teacher_entropy.end(), 10, late);
    r.teacher_batch_entropy.insert(r.teacher_batch_entropy.end(), 10, late_batch);
  };
  fill(2.0, 0.99 * ln_k, 4.0, ln_k);
  EXPECT_EQ(r.collapse(), "uniform");
  fill(2.0, 0.05, 4.0, 0.2);
  EXPECT_EQ(r.collapse(), "one-hot");
  fill(0.99 * ln_k, 1.5, 0.2, 4.0);  // collapsed early, healthy at the end
  EXPECT_EQ(r.collapse(), "");
  EXPECT_EQ(PretrainReport().collapse(), "");  // the VAE's report has no entropies
}

}  // namespace
}  // namespace egowam::pipeline
