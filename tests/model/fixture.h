#pragma once
// Shared helpers for the model tests: the smoke preset with a chosen world head and random
// batches of the right shapes, under a seeded RNG.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>

#include "egowam/core/config.h"
#include "egowam/core/runtime.h"
#include "egowam/data/normalizer.h"
#include "egowam/model/batch.h"
#include "egowam/model/model_config.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model::testing {

inline Config smoke_config(const std::string& head = "none") {
  Config config = Config::load("smoke");
  config.apply_override("model.world.head=" + head);
  return config;
}

inline ModelConfig smoke_model(const std::string& head = "none") {
  return ModelConfig::from_config(smoke_config(head));
}

/// The world head of `m` (nullptr for none), built without drawing from torch's generator so
/// the batches below are the same whatever the head.
inline std::shared_ptr<WorldHeadImpl> random_target_head(const ModelConfig& m) {
  auto generator = at::detail::getDefaultCPUGenerator();
  const auto state = generator.get_state();
  auto head = make_world_head(m);
  generator.set_state(state);
  return head;
}

/// A random batch for `embodiment` with a world target for `m.world.head`; images 32x32.
inline EmbodimentBatch random_batch(const ModelConfig& m, const std::string& embodiment, int64_t b,
                                    int64_t image = 32) {
  const auto& spec = m.embodiment(embodiment);
  EmbodimentBatch batch;
  batch.embodiment = embodiment;
  batch.ego = torch::rand({b, 3, image, image});
  if (spec.wrist_cameras > 0) batch.wrist = torch::rand({b, 2, 3, image, image});
  batch.proprio = torch::randn({b, spec.proprio_dim});
  batch.actions = torch::rand({b, m.chunk_k, m.action_dim}) * 2 - 1;
  if (auto head = random_target_head(m)) batch.world = head->random_target(b, {image, image});
  return batch;
}

/// A random batch with the draws the loader gives every sample (flow-matching u and eps, world
/// seeds, the trunk's dropout seeds).
inline EmbodimentBatch batch_with_draws(const ModelConfig& m, const std::string& embodiment, int64_t b,
                                        int64_t image = 32) {
  auto batch = random_batch(m, embodiment, b, image);
  batch.flow_u = torch::rand({b});
  batch.flow_eps = torch::randn({b, m.chunk_k, m.action_dim});
  if (batch.world.target.defined()) batch.world.seeds = torch::randint(int64_t{1} << 40, {b}, torch::kInt64);
  batch.seeds = torch::randint(int64_t{1} << 40, {b}, torch::kInt64);
  return batch;
}

/// Copies of every parameter's gradient (zeros where it has none), in parameter order.
template <typename Module>
std::vector<torch::Tensor> gradients(Module& module) {
  std::vector<torch::Tensor> out;
  for (const auto& p : module->parameters())
    out.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));
  return out;
}

template <typename Module>
void zero_gradients(Module& module) {
  for (auto& p : module->parameters()) p.mutable_grad() = torch::Tensor();
}

/// Sets LibTorch's intra-op threads for one scope and restores them.
struct ThreadsScope {
  explicit ThreadsScope(int n) : saved(at::get_num_threads()) { at::set_num_threads(n); }
  ~ThreadsScope() { at::set_num_threads(saved); }
  int saved;
};

/// max |a - b| relative to max |b|.
inline double max_rel(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

/// Seeds torch's generator before every test.
class ModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    configure_runtime(1);
    guard_convolution_gradients();
    seed_torch(1234);
  }
};

/// Whether any parameter under `module` has a non-zero gradient.
inline bool has_gradient(const torch::nn::Module& module) {
  for (const auto& p : module.parameters())
    if (p.grad().defined() && p.grad().abs().sum().item<double>() > 0) return true;
  return false;
}

// Normaliser stats whose ranges differ per dimension, so de-normalisation shows in actions.
inline data::NormalizerStats varied_stats(const ModelConfig& m) {
  data::NormalizerStats stats;
  for (const auto& e : m.embodiments) {
    data::QuantileRange action, proprio;
    for (int64_t i = 0; i < m.action_dim; ++i) {
      action.q01.push_back(-0.1 * static_cast<double>(i + 1));
      action.q99.push_back(0.2 * static_cast<double>(i + 1));
    }
    for (int64_t i = 0; i < e.proprio_dim; ++i) {
      proprio.q01.push_back(-1.0 - static_cast<double>(i));
      proprio.q99.push_back(2.0);
    }
    stats.ranges[e.name]["action"] = action;
    stats.ranges[e.name]["proprio"] = proprio;
  }
  return stats;
}

}  // namespace egowam::model::testing
