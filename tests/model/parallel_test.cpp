// model/parallel.h: the OpenMP build really spreads work over the intra-op threads, tasks keep
// the caller's autograd state, and per-task inference gives per-op inference's actions.
#include "egowam/model/parallel.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>
#include <stdexcept>

#include "egowam/core/runtime.h"
#include "egowam/model/wam.h"
#include "fixture.h"

namespace egowam::model {
namespace {

using testing::ModelTest;

using testing::ThreadsScope;

// The intra-op thread that runs each of `tasks` tasks through run_concurrently.
std::vector<int> concurrent_thread_ids(int64_t tasks) {
  std::vector<int> ids(static_cast<size_t>(tasks), -1);
  std::vector<std::function<void()>> work;
  for (int64_t i = 0; i < tasks; ++i) work.push_back([&ids, i] { ids[static_cast<size_t>(i)] = at::get_thread_num(); });
  run_concurrently(work);
  return ids;
}

TEST_F(ModelTest, ConcurrentTasksRunOnDifferentThreads) {
  ThreadsScope threads(2);
  const auto two = concurrent_thread_ids(2);
  EXPECT_EQ(std::set<int>(two.begin(), two.end()), (std::set<int>{0, 1}));  // fails without OpenMP
  const auto five = concurrent_thread_ids(5);
  for (int id : five) EXPECT_TRUE(id == 0 || id == 1) << id;
  at::set_num_threads(1);
  EXPECT_EQ(concurrent_thread_ids(3), (std::vector<int>{0, 0, 0}));
}

TEST_F(ModelTest, ConcurrentTasksKeepTheCallersGradModeAndRethrow) {
  ThreadsScope threads(2);
  auto grad_modes = [] {
    std::vector<int> modes(2, -1);
    run_concurrently({[&] { modes[0] = torch::GradMode::is_enabled(); }, [&] { modes[1] = torch::GradMode::is_enabled(); }});
    return modes;
  };
  EXPECT_EQ(grad_modes(), (std::vector<int>{1, 1}));
  {
    torch::NoGradGuard no_grad;
    EXPECT_EQ(grad_modes(), (std::vector<int>{0, 0}));
  }
  {
    c10::InferenceMode inference;
    EXPECT_EQ(grad_modes(), (std::vector<int>{0, 0}));
  }
  EXPECT_THROW(run_concurrently({[] {}, [] { throw std::runtime_error("task failed"); }}), std::exception);
}

TEST_F(ModelTest, IntraOpThreadsSetsAndRestoresTheThreadCount) {
  ThreadsScope threads(2);
  {
    IntraOpThreads one(1);
    EXPECT_EQ(at::get_num_threads(), 1);
    EXPECT_EQ(concurrent_thread_ids(2), (std::vector<int>{0, 0}));
  }
  EXPECT_EQ(at::get_num_threads(), 2);
  {
    IntraOpThreads unchanged(0);
    EXPECT_EQ(at::get_num_threads(), 2);
  }
  EXPECT_THROW(parse_inference_threads("half"), std::exception);
}

// Selects the inference threading for one test through the kernel seam, and restores it.
struct InferenceScope : KernelScope {
  explicit InferenceScope(InferenceThreads m) : KernelScope(kernels().with(m)) {}
};

TEST_F(ModelTest, PerTaskInferenceGivesPerOpInferencesActions) {
  ThreadsScope threads(2);
  auto m = testing::smoke_model();
  Wam wam(m);
  wam->eval();
  auto robot = testing::random_batch(m, "robot", 1);
  auto human = testing::random_batch(m, "human", 1);
  auto noise = torch::randn({1, m.chunk_k, m.action_dim});
  auto sample = [&](InferenceThreads mode, const EmbodimentBatch& batch) {
    InferenceScope scope(mode);
    c10::InferenceMode inference;
    EXPECT_EQ(wam->per_task(batch.ego), mode == InferenceThreads::kPerTask);
    auto actions = wam->sample_actions(batch, noise, 4);
    EXPECT_EQ(at::get_num_threads(), 2);  // restored after the single-threaded trunk and head
    return actions;
  };
  for (const auto* batch : {&robot, &human}) {
    const auto per_op = sample(InferenceThreads::kPerOp, *batch);
    const auto per_task = sample(InferenceThreads::kPerTask, *batch);
    EXPECT_LT((per_task - per_op).abs().max().item<double>(), 1e-5 * per_op.abs().max().item<double>() + 1e-6);
  }
  // auto: per task for the smoke preset's small stems, never with autograd or on one thread.
  InferenceScope scope(InferenceThreads::kAuto);
  EXPECT_FALSE(wam->per_task(robot.ego));  // grad mode on
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(wam->per_task(robot.ego));
  at::set_num_threads(1);
  EXPECT_FALSE(wam->per_task(robot.ego));
}

}  // namespace
}  // namespace egowam::model

namespace egowam::model {
namespace {

// core/runtime.h guard_convolution_gradients (ModelTest's SetUp calls it): whatever this
// LibTorch, a stem's convolution gradients on one and on two threads are then LibTorch's own
// kernels', and oneDNN is off exactly where the check found a fault.
TEST_F(ModelTest, ConvolutionGradientsOnOneAndTwoThreadsMatchLibTorchsKernelsAfterTheGuard) {
  EXPECT_EQ(at::globalContext().userEnabledMkldnn(), onednn_conv_gradient_fault().empty() || !at::hasMKLDNN());
  torch::manual_seed(3);
  auto first = torch::randn({8, 3, 7, 7}).requires_grad_();
  auto second = torch::randn({8, 8, 3, 3}).requires_grad_();
  const auto image = torch::randn({3, 3, 40, 56});
  auto gradients = [&](int threads) {
    ThreadsScope scope(threads);
    auto y = torch::max_pool2d(torch::relu(torch::conv2d(image, first, {}, 2, 3)), 3, 2, 1);
    return torch::autograd::grad({torch::conv2d(y, second, {}, 1, 1).pow(2).sum()}, {first, second});
  };
  const bool onednn = at::globalContext().userEnabledMkldnn();
  at::globalContext().setUserEnabledMkldnn(false);
  const auto reference = gradients(1);
  at::globalContext().setUserEnabledMkldnn(onednn);
  for (int threads : {1, 2}) {
    const auto got = gradients(threads);
    for (size_t i = 0; i < got.size(); ++i)
      EXPECT_LT(((got[i] - reference[i]).abs().max() / reference[i].abs().max()).item<double>(), 1e-4)
          << "weight " << i << ", " << threads << " thread(s)";
  }
}

}  // namespace
}  // namespace egowam::model
