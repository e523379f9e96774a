// The DINO ViT as the ego-camera encoder of the vision stem: frozen or fine-tuned, and carried
// inside the checkpoint so inference needs no other file.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include <unistd.h>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"
#include "egowam/policy/policy.h"
#include "egowam/targets/vit.h"
#include "fixture.h"

namespace egowam::model {
namespace {

namespace stdfs = std::filesystem;
using testing::has_gradient;
using testing::random_batch;

class DinoEncoderTest : public testing::ModelTest {
 protected:
  void SetUp() override {
    testing::ModelTest::SetUp();
    dir_ = (stdfs::temp_directory_path() / ("egowam_dino_enc_" + std::to_string(getpid()))).string();
    stdfs::remove_all(dir_);
    fs::ensure_dir(dir_);
    // A small ViT with patch 16 (a 32 px test image is a 2x2 grid, interpolated from 4x4).
    targets::Vit vit(targets::VitOptions().dim(24).depth(2).heads(2).mlp_dim(48).patch(16).pos_grid(4));
    weights_ = fs::join(dir_, "dino.safetensors");
    io::save_safetensors(weights_, targets::vit_state(vit), {{"num_attention_heads", "2"}});
  }
  void TearDown() override { stdfs::remove_all(dir_); }

  Config config(bool freeze) const {
    Config c = testing::smoke_config("none");
    c.set("model.vision.ego_encoder", std::string("dino"));
    c.set("model.vision.dino_weights", weights_);
    c.set("model.vision.freeze", freeze);
    return c;
  }

  std::string dir_, weights_;
};

TEST_F(DinoEncoderTest, FrozenViTGetsNoGradientAndTheProjectionDoes) {
  Wam wam(ModelConfig::from_config(config(/*freeze=*/true)));
  auto batch = random_batch(wam->config(), "robot", 2);
  auto tokens = wam->ego_stem()->forward(batch.ego);
  EXPECT_EQ(tokens.sizes(), torch::IntArrayRef({2, wam->config().vision.tokens, wam->config().trunk.width}));
  wam->loss({batch})["total"].backward();
  bool vit_grad = false;
  for (const auto& p : wam->ego_stem()->named_parameters())
    if (p.key().rfind("vit.", 0) == 0 && p.value().grad().defined()) vit_grad = true;
  EXPECT_FALSE(vit_grad);
  EXPECT_TRUE(has_gradient(*wam->ego_stem()));  // projection and queries
}

TEST_F(DinoEncoderTest, FineTunedViTGetsGradient) {
  Wam wam(ModelConfig::from_config(config(/*freeze=*/false)));
  wam->loss({random_batch(wam->config(), "robot", 2)})["total"].backward();
  bool vit_grad = false;
  for (const auto& p : wam->ego_stem()->named_parameters())
    if (p.key().rfind("vit.", 0) == 0 && p.value().grad().defined() && p.value().grad().abs().sum().item<double>() > 0)
      vit_grad = true;
  EXPECT_TRUE(vit_grad);
}

TEST_F(DinoEncoderTest, CheckpointCarriesTheEncoderAndAMissingFileFailsClearly) {
  Config c = config(/*freeze=*/false);
  Wam wam(ModelConfig::from_config(c));
  data::NormalizerStats stats;
  for (const auto& e : wam->config().embodiments) {
    stats.ranges[e.name]["action"].q01.assign(static_cast<size_t>(wam->config().action_dim), -1.0);
    stats.ranges[e.name]["action"].q99.assign(static_cast<size_t>(wam->config().action_dim), 1.0);
    stats.ranges[e.name]["proprio"].q01.assign(static_cast<size_t>(e.proprio_dim), -1.0);
    stats.ranges[e.name]["proprio"].q99.assign(static_cast<size_t>(e.proprio_dim), 1.0);
  }
  const std::string ckpt = fs::join(dir_, "ckpt");
  save_checkpoint(ckpt, *wam, c, stats);
  EXPECT_TRUE(fs::exists(fs::join(ckpt, kEgoEncoderFile)));
  stdfs::remove(weights_);  // inference machine: only the checkpoint
  policy::Policy policy = policy::Policy::load(ckpt);
  // The fine-tuned ViT weights come from the checkpoint, not the copied start point.
  Wam reloaded(ModelConfig::from_config(load_checkpoint_config(ckpt)), false);
  load_weights(ckpt, *reloaded);
  for (const auto& p : wam->ego_stem()->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), reloaded->ego_stem()->named_parameters()[p.key()])) << p.key();

  try {
    ModelConfig::from_config(config(true));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.vision.dino_weights"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::model
