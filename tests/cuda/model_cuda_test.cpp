// The model on a GPU against the CPU (CTest label `cuda`): the loss terms, the gradients and
// an action chunk of every world head agree, bf16 autocast trains, and a checkpoint saved from
// the GPU acts the same through the policy on either. It needs nothing above the policy, so
// scripts/device-check.sh runs it in the EGOWAM_SUBSET=model build. With no CUDA
// device every test skips, unless EGOWAM_TEST_DEVICE=cpu makes the CPU the device under test:
// the same comparisons then run CPU against CPU, which checks the tests themselves where no
// GPU is (scripts/device-check.sh --local).
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include "egowam/core/device.h"
#include "egowam/model/autocast.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/draws.h"
#include "egowam/model/flat_adamw.h"
#include "egowam/model/wam.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/policy/policy.h"
#include "cuda/device_under_test.h"
#include "model/fixture.h"

namespace egowam::model {
namespace {

// Every test here: the device under test (or a skip), TF32 off.
class OnDevice : public testing::ModelTest {
 protected:
  void SetUp() override {
    testing::ModelTest::SetUp();
    auto d = testing::device_under_test();
    if (!d) GTEST_SKIP() << testing::kNoDeviceUnderTest;
    device_ = *d;
    allow_tf32(false);  // fp32 on both sides: TF32 alone moves a product by ~1e-3
  }
  void TearDown() override {
    if (device_.is_cuda()) allow_tf32(true);
  }
  torch::Device device_{torch::kCPU};
};

class ModelOnDevice : public OnDevice, public ::testing::WithParamInterface<std::string> {};

std::vector<EmbodimentBatch> on(const std::vector<EmbodimentBatch>& batches, const torch::Device& device) {
  std::vector<EmbodimentBatch> out = batches;
  for (auto& b : out) to_device(b, device);
  return out;
}

// A model and its copy on the device, the same weights (drawn from `seed`).
std::pair<Wam, Wam> model_and_copy(const ModelConfig& m, const torch::Device& device, bool with_world_head = true,
                                   uint64_t seed = 11) {
  seed_torch(seed);
  Wam cpu(m, with_world_head);
  seed_torch(seed);
  Wam copy(m, with_world_head);
  copy->to(device);
  return {cpu, copy};
}

// One training step's loss terms of `batches` on the CPU and the device: within 1e-4 relative,
// each gradient within 1e-3 of its largest entry (cuDNN's convolution algorithms sum in other
// orders than oneDNN's). Returns the CPU's total.
double expect_the_steps_agree(Wam& cpu, Wam& dev, const std::vector<EmbodimentBatch>& batches,
                              const torch::Device& device) {
  auto a = cpu->loss(batches);
  auto b = dev->loss(on(batches, device));
  EXPECT_EQ(a.size(), b.size());
  for (const auto& [name, value] : a) {
    if (!b.count(name)) {
      ADD_FAILURE() << "no " << name << " on the device";
      continue;
    }
    const double x = value.item<double>(), y = b.at(name).item<double>();
    EXPECT_NEAR(y, x, 1e-4 * std::abs(x) + 1e-6) << name;
  }
  a.at("total").backward();
  b.at("total").backward();
  const auto ga = testing::gradients(cpu), gb = testing::gradients(dev);
  EXPECT_EQ(ga.size(), gb.size());
  const auto names = cpu->named_parameters().keys();
  for (size_t i = 0; i < std::min(ga.size(), gb.size()); ++i) {
    if (ga[i].abs().max().item<double>() == 0) continue;  // unused by this step (another head's stem)
    EXPECT_LT(testing::max_rel(gb[i].cpu(), ga[i]), 1e-3) << names[i];
  }
  return a.at("total").item<double>();
}

// Every world head: a robot and a human batch (the robot's world target valid for 3 of its 4
// samples), the loader's per-sample draws.
TEST_P(ModelOnDevice, LossTermsAndGradientsMatchTheCpu) {
  const auto m = testing::smoke_model(GetParam());
  auto [cpu, dev] = model_and_copy(m, device_);
  std::vector<EmbodimentBatch> batches{testing::batch_with_draws(m, "robot", 4),
                                       testing::batch_with_draws(m, "human", 3)};
  if (batches[0].world.target.defined()) batches[0].world.valid = torch::tensor({1, 0, 1, 1}, torch::kBool);
  expect_the_steps_agree(cpu, dev, batches, device_);
}

// The policy's path: eval mode, no world head, inference mode; the same noise on both.
TEST_P(ModelOnDevice, AnActionChunkMatchesTheCpu) {
  const auto m = testing::smoke_model(GetParam());
  auto [cpu, dev] = model_and_copy(m, device_, /*with_world_head=*/false, /*seed=*/5);
  cpu->eval();
  dev->eval();
  auto obs = testing::random_batch(m, "robot", 1);
  const auto noise = torch::randn({1, m.chunk_k, m.action_dim});
  c10::InferenceMode inference;
  const auto a = cpu->sample_actions(obs, noise, 10);
  const auto b = dev->sample_actions(on({obs}, device_)[0], noise.to(device_), 10).cpu();
  ASSERT_EQ(a.sizes(), b.sizes());
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-3);
  EXPECT_GT(a.abs().max().item<double>(), 1e-2);  // a chunk, not zeros
}

// A training step with the trunk's dropout and drop-path on: the device draws the CPU's
// per-sample masks (model/draws.h), so the terms and gradients agree as they do without.
TEST_P(ModelOnDevice, ATrainingStepWithTrunkDropoutMatchesTheCpu) {
  Config config = testing::smoke_config(GetParam());
  config.apply_override("model.trunk.dropout=0.2");
  config.apply_override("model.trunk.drop_path=0.3");
  const auto m = ModelConfig::from_config(config);
  auto [cpu, dev] = model_and_copy(m, device_);
  const std::vector<EmbodimentBatch> batches{testing::batch_with_draws(m, "robot", 4),
                                             testing::batch_with_draws(m, "human", 3)};
  const double total = expect_the_steps_agree(cpu, dev, batches, device_);
  cpu->eval();  // the step did drop out: eval mode's total is another
  EXPECT_GT(std::abs(cpu->loss(batches).at("total").item<double>() - total), 1e-4);
}

INSTANTIATE_TEST_SUITE_P(EveryWorldHead, ModelOnDevice, ::testing::ValuesIn(world_head_names()));

// The masks themselves: bit for bit the CPU's, dropout and drop-path, seeds kept on the CPU
// (as the loader's batches keep them) or moved to the device.
TEST_F(OnDevice, PerSampleMasksAreTheCpusBitForBit) {
  const auto seeds = torch::arange(5, torch::kInt64) * 104729 - 77;
  const auto x = torch::randn({5, 7, 33});
  const auto cpu = sample_dropout(x, 0.3, true, seeds, 17);
  EXPECT_TRUE(torch::equal(sample_dropout(x.to(device_), 0.3, true, seeds, 17).cpu(), cpu));
  EXPECT_TRUE(torch::equal(sample_dropout(x.to(device_), 0.3, true, seeds.to(device_), 17).cpu(), cpu));
  const auto path = sample_drop_path(x, 0.5, true, seeds, 4);
  EXPECT_TRUE(torch::equal(sample_drop_path(x.to(device_), 0.5, true, seeds, 4).cpu(), path));
  EXPECT_TRUE(torch::equal(keep_mask_by_tensor_ops(seeds, 231, 0.7, 17, device_).cpu(),
                           sample_dropout(torch::ones({5, 231}), 0.3, true, seeds, 17)));
}

// bf16 autocast around the forward (as train.precision: fp32 weights, gradients and AdamW
// state) lowers the loss of a fixed batch with fixed draws: after 40 steps at lr 1e-3 the total
// is under 60 % of the first step's, and every step's loss is finite.
TEST_F(OnDevice, Bf16AutocastTrainingLowersTheLossOnAFixedBatch) {
  seed_torch(3);
  const auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  wam->to(device_);
  auto batches = on({testing::batch_with_draws(m, "robot", 6), testing::batch_with_draws(m, "human", 6)}, device_);
  torch::optim::AdamW adam(wam->parameters(), torch::optim::AdamWOptions(1e-3));
  FlatAdamW flat(adam);
  std::vector<double> losses;
  for (int step = 0; step < 40; ++step) {
    flat.zero_grad();
    LossTerms terms;
    {
      Bf16Autocast autocast(device_);
      terms = wam->loss(batches);
    }
    EXPECT_FALSE(any_autocast());  // off again after the scope
    auto total = terms.at("total").to(torch::kFloat32);
    total.backward();
    flat.bind();
    flat.clip_grad_norm(1.0);
    flat.step();
    losses.push_back(total.item<double>());
    ASSERT_TRUE(std::isfinite(losses.back())) << "step " << step;
  }
  for (const auto& p : wam->parameters()) EXPECT_EQ(p.scalar_type(), torch::kFloat32);
  EXPECT_LT(losses.back(), 0.6 * losses.front()) << "first " << losses.front() << ", last " << losses.back();
}

// A model trained a step on the device (its weights the device's), saved, loaded by the policy
// on the CPU and on the device: the same de-normalised chunk from the same observation and seed.
TEST_F(OnDevice, ACheckpointSavedFromTheDeviceActsTheSameThroughThePolicyOnTheCpu) {
  seed_torch(9);
  Config config = testing::smoke_config("flow3d");
  config.apply_override("model.image_size=[32, 32]");
  const auto m = ModelConfig::from_config(config);
  Wam wam(m);
  wam->to(device_);
  auto batches = on({testing::batch_with_draws(m, "robot", 2), testing::batch_with_draws(m, "human", 2)}, device_);
  torch::optim::AdamW adam(wam->parameters(), torch::optim::AdamWOptions(1e-2));
  wam->loss(batches).at("total").backward();
  adam.step();
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("egowam_cuda_policy_" + std::to_string(::getpid()))).string();
  struct RemoveAtEnd {
    std::string dir;
    ~RemoveAtEnd() { std::filesystem::remove_all(dir); }
  } remove_at_end{dir};
  save_checkpoint(dir, *wam, config, testing::varied_stats(m));

  std::vector<uint8_t> ego(40 * 48 * 3), wrist(32 * 32 * 3);
  for (size_t i = 0; i < ego.size(); ++i) ego[i] = static_cast<uint8_t>((i * 7) % 251);
  for (size_t i = 0; i < wrist.size(); ++i) wrist[i] = static_cast<uint8_t>((i * 13) % 253);
  policy::Observation obs;
  obs.embodiment = "robot";
  obs.ego = {ego.data(), 40, 48};
  obs.wrist = {{wrist.data(), 32, 32}, {wrist.data(), 32, 32}};
  for (int i = 0; i < 14; ++i) obs.proprio.push_back(0.1f * static_cast<float>(i));
  policy::PolicyOptions on_cpu, on_device;
  on_device.device = device_.str();
  const auto a = policy::Policy::load(dir, on_cpu).act(obs);
  const auto b = policy::Policy::load(dir, on_device).act(obs);
  ASSERT_EQ(a.values.size(), b.values.size());
  ASSERT_GT(a.values.size(), 0u);
  double largest = 0;
  for (size_t i = 0; i < a.values.size(); ++i) {
    EXPECT_NEAR(b.values[i], a.values[i], 1e-3) << i;
    largest = std::max(largest, static_cast<double>(std::abs(a.values[i])));
  }
  EXPECT_GT(largest, 1e-2);  // a chunk, not zeros
}

}  // namespace
}  // namespace egowam::model
