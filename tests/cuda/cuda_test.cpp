// The GPU path, run by scripts/device-check.sh on a machine with CUDA (CTest label `cuda`; CI's
// CPU machines skip the label, and on a CUDA-less LibTorch every test here skips itself).
// What they check: a train step on CUDA gives the CPU's losses, a CUDA-trained checkpoint acts
// the same on the CPU and on the GPU, bf16 autocast trains, and a resume on CUDA is exact.
#include <gtest/gtest.h>
#include <torch/cuda.h>

#include <filesystem>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/io/episode_store.h"
#include "egowam/policy/policy.h"
#include "egowam/run/run_dir.h"
#include "egowam/train/trainer.h"
#include "train/tiny_dataset.h"

namespace egowam::train {
namespace {

namespace stdfs = std::filesystem;

class CudaTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    configure_runtime(0);
    root_ = testing::write_tiny_training_dataset("egowam_cuda_test");
  }
  static void TearDownTestSuite() { stdfs::remove_all(root_); }
  void SetUp() override {
    if (!torch::cuda::is_available()) GTEST_SKIP() << "this LibTorch has no CUDA device";
  }
  static Config config(const std::string& device) {
    Config c = Config::load("smoke");
    c.apply_overrides({"train.data.robot=" + fs::join(root_, "data"), "train.data.human=" + fs::join(root_, "data"),
                       "train.steps=6", "train.warmup_steps=2", "train.batch.robot=3", "train.batch.human=3",
                       "train.log_every=1", "train.checkpoint_every=3", "model.world.head=flow3d",
                       "model.world.flow3d.points=16", "train.device=" + device});
    return c;
  }
  static std::string run_dir(const std::string& name) { return fs::join(root_, name); }
  static std::string root_;
};
std::string CudaTest::root_;

TEST_F(CudaTest, TrainStepsOnCudaGiveTheCpuLosses) {
  TrainResult cpu = train(config("cpu"), run_dir("cpu"));
  TrainResult cuda = train(config("cuda"), run_dir("cuda"));
  ASSERT_EQ(cpu.total_loss.size(), cuda.total_loss.size());
  for (size_t i = 0; i < cpu.total_loss.size(); ++i)
    EXPECT_NEAR(cuda.total_loss[i], cpu.total_loss[i], 1e-3 * std::abs(cpu.total_loss[i]) + 1e-5) << "step " << i;
}

TEST_F(CudaTest, ACudaCheckpointActsTheSameOnTheCpu) {
  TrainResult run = train(config("cuda"), run_dir("cuda_policy"));
  auto episode = io::read_episode(io::Dataset::open(fs::join(root_, "data")).episodes_of("robot")[0].path);
  const auto& ego = episode.cameras.at("ego");
  const auto& wl = episode.cameras.at("wrist_left");
  const auto& wr = episode.cameras.at("wrist_right");
  policy::Observation obs;
  obs.embodiment = "robot";
  obs.ego = {ego.rgb.data(), ego.height, ego.width};
  obs.wrist = {{wl.rgb.data(), wl.height, wl.width}, {wr.rgb.data(), wr.height, wr.width}};
  obs.proprio.assign(14, 0.1f);
  policy::PolicyOptions on_cpu, on_cuda;
  on_cuda.device = "cuda";
  auto a = policy::Policy::load(run.checkpoint, on_cpu).act(obs);
  auto b = policy::Policy::load(run.checkpoint, on_cuda).act(obs);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) EXPECT_NEAR(a.values[i], b.values[i], 1e-3) << i;
}

TEST_F(CudaTest, Bf16AutocastAndAnExactResumeOnCuda) {
  Config c = config("cuda");
  c.apply_override("train.precision=auto");
  TrainResult whole = train(c, run_dir("bf16_whole"));
  for (double loss : whole.total_loss) EXPECT_TRUE(std::isfinite(loss));
  c.apply_override("train.stop_after=3");
  train(c, run_dir("bf16_cut"));
  TrainResult rest = resume(run_dir("bf16_cut"), {"train.stop_after=0"});
  ASSERT_EQ(rest.total_loss.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(rest.total_loss[i], whole.total_loss[3 + i]) << "step " << 3 + i;
}

// With train.device=cuda the trainer has the loader's workers pin every batch, so that the
// copies to the GPU do not block.
TEST_F(CudaTest, TheLoadersBatchesArePinnedForCuda) {
  auto loader = testing::loader_of(config("cuda"), [](LoaderOptions& o) { o.pin_memory = true; });
  for (auto& batch : loader->make(0)) {
    int tensors = 0;
    model::for_each_tensor(batch, [&](torch::Tensor& t) {
      EXPECT_TRUE(t.is_pinned()) << batch.embodiment;
      ++tensors;
    });
    EXPECT_GE(tensors, 5) << batch.embodiment;
  }
}

}  // namespace
}  // namespace egowam::train
