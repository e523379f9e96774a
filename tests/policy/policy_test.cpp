#include "egowam/policy/policy.h"

#include <gtest/gtest.h>

#include <limits>
#include <torch/torch.h>

#include <ATen/CPUGeneratorImpl.h>
#include <filesystem>

#include "../model/fixture.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/io/safetensors.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"

namespace egowam::policy {
namespace {

namespace stdfs = std::filesystem;

using model::testing::varied_stats;

class PolicyTest : public model::testing::ModelTest {
 protected:
  void SetUp() override {
    ModelTest::SetUp();
    dir_ = (stdfs::temp_directory_path() / ("egowam_policy_test_" + std::to_string(::getpid()))).string();
    stdfs::remove_all(dir_);
    config_ = model::testing::smoke_config("flow3d");
    config_.apply_override("model.image_size=[32, 32]");
    m_ = model::ModelConfig::from_config(config_);
    wam_ = model::Wam(m_);
    stats_ = varied_stats(m_);
    model::save_checkpoint(dir_, *wam_, config_, stats_);
    // A raw robot observation.
    ego_ = std::vector<uint8_t>(48 * 40 * 3);
    wrist_ = std::vector<uint8_t>(32 * 32 * 3);
    for (size_t i = 0; i < ego_.size(); ++i) ego_[i] = static_cast<uint8_t>((i * 7) % 251);
    for (size_t i = 0; i < wrist_.size(); ++i) wrist_[i] = static_cast<uint8_t>((i * 13) % 253);
    obs_.embodiment = "robot";
    obs_.ego = {ego_.data(), 48, 40};
    obs_.wrist = {{wrist_.data(), 32, 32}, {wrist_.data(), 32, 32}};
    for (int i = 0; i < 14; ++i) obs_.proprio.push_back(0.1f * static_cast<float>(i));
  }
  void TearDown() override { stdfs::remove_all(dir_); }

  std::string dir_;
  Config config_;
  model::ModelConfig m_;
  model::Wam wam_ = nullptr;
  data::NormalizerStats stats_;
  std::vector<uint8_t> ego_, wrist_;
  Observation obs_;
};

TEST_F(PolicyTest, CheckpointFolderIsComplete) {
  for (const char* file : {"weights.safetensors", "config.yaml", "stats.json", "meta.json"})
    EXPECT_TRUE(fs::exists(fs::join(dir_, file))) << file;
  // Saving again replaces the folder atomically.
  model::save_checkpoint(dir_, *wam_, config_, stats_);
  EXPECT_TRUE(fs::exists(fs::join(dir_, "weights.safetensors")));

  // The weights are a plain safetensors file: every parameter under its dotted name, bit-exact.
  std::map<std::string, std::string> metadata;
  auto saved = io::load_safetensors(fs::join(dir_, "weights.safetensors"), &metadata);
  EXPECT_EQ(metadata["format"], model::kCheckpointFormat);
  EXPECT_EQ(metadata["version"], std::to_string(model::kCheckpointVersion));
  size_t parameters = 0;
  for (const auto& p : wam_->named_parameters(true)) {
    ++parameters;
    ASSERT_TRUE(saved.count(p.key())) << p.key();
    EXPECT_TRUE(torch::equal(saved[p.key()], p.value().detach())) << p.key();
  }
  EXPECT_GE(saved.size(), parameters);

  // A safetensors file that is not an egowam checkpoint is refused, naming the file.
  io::save_safetensors(fs::join(dir_, "weights.safetensors"), saved, {{"format", "pt"}});
  try {
    Policy::load(dir_);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("weights.safetensors"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'pt'"), std::string::npos) << e.what();
  }
}

// What a folder that is not a checkpoint lacks, in one line: the folder, its config, its weights
// (a run folder whose training stopped before the first checkpoint).
TEST_F(PolicyTest, AFolderThatIsNoCheckpointSaysWhatItLacks) {
  const auto error = [](const std::string& dir) {
    try {
      Policy::load(dir);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string missing = dir_ + "_missing";
  EXPECT_EQ(error(missing), missing + ": no such checkpoint folder");
  const std::string empty = dir_ + "_empty";
  fs::ensure_dir(empty);
  EXPECT_EQ(error(empty), empty + ": not a checkpoint folder (no config.yaml)");
  stdfs::copy_file(fs::join(dir_, "config.yaml"), fs::join(empty, "config.yaml"));
  EXPECT_NE(error(empty).find(empty + ": a run folder without a checkpoint"), std::string::npos) << error(empty);
  stdfs::remove_all(empty);
}

TEST_F(PolicyTest, PolicyHasNoWorldHeadParameters) {
  auto policy = Policy::load(dir_);
  const int64_t head = model::parameter_count(*wam_, "world_head.");
  ASSERT_GT(head, 0);
  EXPECT_EQ(policy.parameter_count(), model::parameter_count(*wam_) - head);
  EXPECT_EQ(policy.chunk_steps(), m_.chunk_k);
  EXPECT_EQ(policy.action_dims(), m_.action_dim);
}

TEST_F(PolicyTest, DeterministicForSeedAndEqualToTrainingEuler) {
  PolicyOptions options;
  options.seed = 5;
  auto a = Policy::load(dir_, options).act(obs_);
  auto b = Policy::load(dir_, options).act(obs_);
  ASSERT_EQ(a.steps, m_.chunk_k);
  ASSERT_EQ(a.dims, m_.action_dim);
  EXPECT_EQ(a.values, b.values);
  options.seed = 6;
  EXPECT_NE(Policy::load(dir_, options).act(obs_).values, a.values);

  // The same chunk from the training model: same preprocessing and noise, WamImpl::sample_actions.
  torch::NoGradGuard no_grad;
  wam_->eval();
  auto to_image = [&](const ImageU8& img) {
    auto x = torch::from_blob(const_cast<uint8_t*>(img.data), {img.height, img.width, 3}, torch::kUInt8)
                 .permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat) / 255.0;
    return torch::nn::functional::interpolate(x, torch::nn::functional::InterpolateFuncOptions()
                                                     .size(std::vector<int64_t>{32, 32})
                                                     .mode(torch::kBilinear)
                                                     .align_corners(false));
  };
  model::EmbodimentBatch batch;
  batch.embodiment = "robot";
  batch.ego = to_image(obs_.ego);
  batch.wrist = torch::stack({to_image(obs_.wrist[0]), to_image(obs_.wrist[1])}, 1);
  std::vector<float> proprio = obs_.proprio;
  stats_.at("robot", "proprio").normalize(proprio.data(), 1);
  batch.proprio = torch::from_blob(proprio.data(), {1, 14}, torch::kFloat).clone();
  auto generator = at::make_generator<at::CPUGeneratorImpl>(5);
  auto noise = torch::randn({1, m_.chunk_k, m_.action_dim}, generator, torch::kFloat);
  auto chunk = wam_->sample_actions(batch, noise, m_.action_head.steps).contiguous();
  std::vector<float> expected(chunk.data_ptr<float>(), chunk.data_ptr<float>() + chunk.numel());
  stats_.at("robot", "action").denormalize(expected.data(), m_.chunk_k);
  ASSERT_EQ(expected.size(), a.values.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR(a.values[i], expected[i], 1e-5) << i;
}

// Lockstep evaluation (eval --batch-episodes): one forward pass for several observations, each
// with its own noise stream, gives each the chunk a batch of one gives it, to kernel rounding.
TEST_F(PolicyTest, ABatchOfObservationsGivesEachItsOwnChunk) {
  Policy policy = Policy::load(dir_, {});
  // Three observations that differ in image and proprio, three streams of their own seeds.
  std::vector<std::vector<uint8_t>> egos;
  std::vector<Observation> observations;
  for (int b = 0; b < 3; ++b) {
    egos.push_back(ego_);
    for (size_t i = 0; i < egos.back().size(); ++i) egos.back()[i] = static_cast<uint8_t>((i * (7 + 2 * b)) % 251);
  }
  for (int b = 0; b < 3; ++b) {
    Observation o = obs_;
    o.ego = {egos[b].data(), 48, 40};
    for (auto& v : o.proprio) v += 0.05f * static_cast<float>(b);
    observations.push_back(o);
  }
  std::vector<NoiseStream> streams{NoiseStream(11), NoiseStream(12), NoiseStream(13)};
  std::vector<ActionChunk> alone;
  for (int b = 0; b < 3; ++b) alone.push_back(policy.act(observations[b], streams[b]));
  for (int b = 0; b < 3; ++b) streams[b].reseed(11 + b);
  const auto batched = policy.act_batch({&observations[0], &observations[1], &observations[2]},
                                        {&streams[0], &streams[1], &streams[2]});
  ASSERT_EQ(batched.size(), 3u);
  for (int b = 0; b < 3; ++b) {
    ASSERT_EQ(batched[b].values.size(), alone[b].values.size());
    float worst = 0;
    for (size_t i = 0; i < alone[b].values.size(); ++i)
      worst = std::max(worst, std::abs(batched[b].values[i] - alone[b].values[i]));
    EXPECT_LE(worst, 1e-5f) << "observation " << b;
  }
  // The observations' chunks differ (the comparison above could fail), and so do the streams'.
  EXPECT_GT(std::abs(alone[0].values[0] - alone[1].values[0]), 1e-4f);
  // One stream per observation, one embodiment per batch.
  EXPECT_THROW(policy.act_batch({&observations[0], &observations[1]}, {&streams[0]}), Error);
  Observation human = observations[1];
  human.embodiment = "human";
  EXPECT_THROW(policy.act_batch({&observations[0], &human}, {&streams[0], &streams[1]}), Error);
}

TEST_F(PolicyTest, EmaWeightsReplaceTheTrainedOnesWhenPresent) {
  PolicyOptions options;
  options.seed = 3;
  const auto raw = Policy::load(dir_, options).act(obs_);
  EXPECT_FALSE(Policy::load(dir_, options).uses_ema());
  options.weights = "ema";
  try {
    Policy::load(dir_, options);
    FAIL() << "expected an error: no EMA file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(model::kEmaFile), std::string::npos) << e.what();
  }

  // A second model's parameters as the moving average: the policy must then act like that model.
  model::Wam other(m_);
  std::map<std::string, torch::Tensor> average;
  for (const auto& p : other->named_parameters(true)) average[p.key()] = p.value().detach();
  io::save_safetensors(fs::join(dir_, model::kEmaFile), average, {{"format", model::kEmaFormat}});
  const std::string other_dir = dir_ + "_other";
  model::save_checkpoint(other_dir, *other, config_, stats_);
  options.weights = "auto";
  auto with_ema = Policy::load(dir_, options);
  EXPECT_TRUE(with_ema.uses_ema());
  const auto ema = with_ema.act(obs_);
  EXPECT_EQ(ema.values, Policy::load(other_dir, options).act(obs_).values);
  EXPECT_NE(ema.values, raw.values);
  stdfs::remove_all(other_dir);
  options.weights = "raw";
  EXPECT_EQ(Policy::load(dir_, options).act(obs_).values, raw.values);

  // An EMA file lacking a parameter, or not marked as EMA, is refused naming the file.
  average.erase(average.begin());
  io::save_safetensors(fs::join(dir_, model::kEmaFile), average, {{"format", model::kEmaFormat}});
  options.weights = "auto";
  EXPECT_THROW(Policy::load(dir_, options), Error);
  io::save_safetensors(fs::join(dir_, model::kEmaFile), average, {{"format", "pt"}});
  try {
    Policy::load(dir_, options);
    FAIL() << "expected an error: wrong format";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'pt'"), std::string::npos) << e.what();
  }
  options.weights = "newest";
  EXPECT_THROW(Policy::load(dir_, options), Error);
}

TEST_F(PolicyTest, WorldPosesComposeCameraPose) {
  auto policy = Policy::load(dir_);
  auto chunk = policy.act(obs_);
  Eigen::Matrix4d T_world_cam = Eigen::Matrix4d::Identity();
  T_world_cam.block<3, 3>(0, 0) << 0, -1, 0, 1, 0, 0, 0, 0, 1;  // 90 degrees about z
  T_world_cam.block<3, 1>(0, 3) << 0.5, -0.2, 1.0;
  auto steps = policy.world_poses(chunk, T_world_cam);
  ASSERT_EQ(static_cast<int64_t>(steps.size()), chunk.steps);
  for (int64_t i = 0; i < chunk.steps; ++i) {
    // ypr layout: left xyz at 0..2, left gripper at 6, right xyz at 7..9, right gripper at 13 (camera frame).
    Eigen::Vector3d p_cam_left(chunk.at(i, 0), chunk.at(i, 1), chunk.at(i, 2));
    Eigen::Vector3d p_cam_right(chunk.at(i, 7), chunk.at(i, 8), chunk.at(i, 9));
    Eigen::Vector3d p_world_left = T_world_cam.block<3, 3>(0, 0) * p_cam_left + T_world_cam.block<3, 1>(0, 3);
    Eigen::Vector3d p_world_right = T_world_cam.block<3, 3>(0, 0) * p_cam_right + T_world_cam.block<3, 1>(0, 3);
    EXPECT_LT((steps[i].T_world_ee_left.block<3, 1>(0, 3) - p_world_left).norm(), 1e-5);
    EXPECT_LT((steps[i].T_world_ee_right.block<3, 1>(0, 3) - p_world_right).norm(), 1e-5);
    EXPECT_NEAR(steps[i].gripper_left, chunk.at(i, 6), 1e-6);
    EXPECT_NEAR(steps[i].gripper_right, chunk.at(i, 13), 1e-6);
  }
}

TEST_F(PolicyTest, BadObservationsFail) {
  auto policy = Policy::load(dir_);
  auto dog = obs_;
  dog.embodiment = "dog";
  EXPECT_THROW(policy.act(dog), Error);
  auto short_proprio = obs_;
  short_proprio.proprio.pop_back();
  EXPECT_THROW(policy.act(short_proprio), Error);
  auto no_wrist = obs_;
  no_wrist.wrist.clear();
  EXPECT_THROW(policy.act(no_wrist), Error);
  EXPECT_THROW(Policy::load(dir_ + "_missing"), Error);
}

// Issue 15, finding 10: a NaN weight gives NaN actions; the policy refuses to hand them out
// (eval exits 1 naming the checkpoint instead of writing a normal summary).
TEST_F(PolicyTest, NonFiniteActionsAreAnErrorNamingTheCheckpoint) {
  {
    torch::NoGradGuard no_grad;
    for (auto& p : wam_->named_parameters(true))
      if (p.key().rfind("action_head.", 0) == 0) p.value().fill_(std::numeric_limits<float>::quiet_NaN());
  }
  const std::string nan_dir = dir_ + "_nan";
  model::save_checkpoint(nan_dir, *wam_, config_, stats_);
  auto policy = Policy::load(nan_dir);
  try {
    policy.act(obs_);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(nan_dir), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
  stdfs::remove_all(nan_dir);
}

}  // namespace
}  // namespace egowam::policy
