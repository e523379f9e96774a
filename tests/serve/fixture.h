#pragma once
// A served smoke checkpoint for the serve tests: random weights (the tests compare the server
// with the same policy in process), 32x32 images, a robot with wrist cameras.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "../model/fixture.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"
#include "egowam/policy/policy.h"
#include "egowam/serve/server.h"

namespace egowam::serve::testing {

using model::testing::varied_stats;

/// Writes a smoke checkpoint with random weights to `dir`.
inline void write_checkpoint(const std::string& dir, int image_size = 32) {
  Config config = model::testing::smoke_config("none");
  config.apply_override("model.image_size=[" + std::to_string(image_size) + ", " + std::to_string(image_size) + "]");
  const auto m = model::ModelConfig::from_config(config);
  model::Wam wam(m);
  model::save_checkpoint(dir, *wam, config, varied_stats(m));
}

/// A server of a checkpoint on a free loopback port.
inline std::unique_ptr<Server> start_server(const std::string& dir, ServerOptions options = {}) {
  options.host = "127.0.0.1";
  options.port = 0;
  policy::Policy policy = policy::Policy::load(dir);
  ModelSpec spec = model_spec(policy, dir, 0);
  return std::make_unique<Server>(std::move(policy), spec, options);
}

/// A robot observation at `size` x `size` with deterministic content.
struct TestObservation {
  explicit TestObservation(int size = 32, int64_t proprio_dim = 14, uint8_t salt = 0) {
    ego.resize(static_cast<size_t>(size * size * 3));
    wrist.resize(ego.size());
    for (size_t i = 0; i < ego.size(); ++i) {
      ego[i] = static_cast<uint8_t>((i * 7 + salt) % 251);
      wrist[i] = static_cast<uint8_t>((i * 13 + 3 * salt) % 253);
    }
    obs.embodiment = "robot";
    obs.ego = {ego.data(), size, size};
    obs.wrist = {{wrist.data(), size, size}, {wrist.data(), size, size}};
    for (int64_t i = 0; i < proprio_dim; ++i) obs.proprio.push_back(0.1f * static_cast<float>(i) - 0.02f * salt);
  }
  TestObservation(const TestObservation&) = delete;
  std::vector<uint8_t> ego, wrist;
  policy::Observation obs;
};

class ServeTest : public model::testing::ModelTest {
 protected:
  void SetUp() override {
    ModelTest::SetUp();
    dir_ = (std::filesystem::temp_directory_path() / ("egowam_serve_test_" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(dir_);
    write_checkpoint(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// The in-process chunks of `obs` for noise seed `seed`: the first `count` draws.
  std::vector<policy::ActionChunk> in_process(const policy::Observation& obs, uint64_t seed, int count = 1) {
    policy::PolicyOptions options;
    options.seed = seed;
    policy::Policy policy = policy::Policy::load(dir_, options);
    std::vector<policy::ActionChunk> out;
    for (int i = 0; i < count; ++i) out.push_back(policy.act(obs));
    return out;
  }

  std::string dir_;
};

inline void expect_same_chunk(const policy::ActionChunk& a, const policy::ActionChunk& b) {
  ASSERT_EQ(a.steps, b.steps);
  ASSERT_EQ(a.dims, b.dims);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) EXPECT_FLOAT_EQ(a.values[i], b.values[i]) << "value " << i;
}

}  // namespace egowam::serve::testing
