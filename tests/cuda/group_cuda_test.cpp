// Data-parallel collectives on the device (CTest label `cuda`): train/process_group.h's
// parameter broadcast and bucketed gradient averaging of a model on a GPU, in two ranks started
// by the test itself (this executable again, one process a rank). On one GPU both ranks share it
// and their collectives run on Gloo (NCCL refuses two ranks of one GPU); with two GPUs and NCCL in
// the build each rank has its own and they run on NCCL. A group of one checks NCCL on one GPU.
// The whole trainer needs the full build; these need the model subset only, so
// scripts/device-check.sh runs them on a GPU machine. No device: they skip (EGOWAM_TEST_DEVICE=cpu
// runs them on the CPU, over Gloo).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "cuda/device_under_test.h"
#include "egowam/core/fs.h"
#include "egowam/core/runtime.h"
#include "egowam/model/flat_adamw.h"
#include "egowam/model/wam.h"
#include "egowam/train/distributed.h"
#include "model/fixture.h"
#include "ranks.h"
#include "train/process_group.h"

namespace egowam::train {
namespace {

namespace stdfs = std::filesystem;

// Two GPUs and NCCL: a rank a GPU, on NCCL. Otherwise every rank on the device under test, Gloo.
bool ranks_on_nccl() { return nccl_available() && torch::cuda::device_count() >= 2; }

torch::Device rank_device(const torch::Device& device, int local_rank) {
  if (device.is_cuda() && ranks_on_nccl()) return torch::Device(torch::kCUDA, static_cast<int8_t>(local_rank));
  return device;
}

torch::Tensor flat_parameters(model::Wam& wam) {
  std::vector<torch::Tensor> flat;
  for (const auto& p : wam->parameters()) flat.push_back(p.detach().reshape(-1).cpu());
  return torch::cat(flat);
}

// A rank's batches: the same model config on every rank, other samples on each.
std::vector<model::EmbodimentBatch> rank_batches(const model::ModelConfig& m, int rank, const torch::Device& device) {
  seed_torch(100 + static_cast<uint64_t>(rank));
  std::vector<model::EmbodimentBatch> batches{model::testing::batch_with_draws(m, "robot", 3),
                                              model::testing::batch_with_draws(m, "human", 2)};
  for (auto& b : batches) model::to_device(b, device);
  return batches;
}

// What a rank does (the test's child process): join, broadcast rank 0's weights over its own
// (drawn from another seed), then the averaged gradient of its batches, with buckets started
// inside the backward and after it. Writes, as tensors: the weights after the broadcast, its
// own gradient, the two averages, and how many buckets started inside the backward.
void run_rank(const torch::Device& device, const std::string& out) {
  const WorldInfo world = world_from_environment();
  const auto here = rank_device(device, world.local_rank);
  ProcessGroup group(world, std::chrono::seconds(60), here.is_cuda() && ranks_on_nccl());
  const auto m = model::testing::smoke_model("flow3d");
  seed_torch(7 + static_cast<uint64_t>(world.rank));  // other weights on each rank, until the broadcast
  model::Wam wam(m);
  wam->to(here);
  std::vector<torch::Tensor> params;
  for (const auto& p : wam->parameters()) params.push_back(p.data());
  group.broadcast(params, "the parameter broadcast");
  const auto weights = flat_parameters(wam);

  torch::optim::AdamW adam(wam->parameters(), torch::optim::AdamWOptions(1e-3));
  model::FlatAdamW flat(adam);
  const auto batches = rank_batches(m, world.rank, here);
  auto backward = [&](GradientAverager* averager) {
    flat.zero_grad();
    if (averager) averager->arm();
    wam->loss(batches).at("total").backward();
    flat.bind();
  };
  backward(nullptr);
  const auto own = flat.flat_grad().cpu().clone();
  std::vector<torch::Tensor> averaged;
  int64_t started_inside = 0, buckets = 0;
  for (const bool overlap : {true, false}) {
    GradientAverager averager(group, flat.flat_grad(), flat.trained(), /*bucket_bytes=*/64 << 10, overlap);
    backward(&averager);
    averager.finish();
    averaged.push_back(flat.flat_grad().cpu().clone());
    if (overlap) started_inside = averager.started_in_backward();
    buckets = averager.buckets();
  }
  group.barrier("the end");
  torch::save(std::vector<torch::Tensor>{weights, own, averaged[0], averaged[1],
                                         torch::tensor({started_inside, buckets})},
              out + "/rank" + std::to_string(world.rank) + ".pt");
}

class GroupOnDevice : public model::testing::ModelTest {
 protected:
  void SetUp() override {
    model::testing::ModelTest::SetUp();
    auto d = model::testing::device_under_test();
    if (!d) GTEST_SKIP() << model::testing::kNoDeviceUnderTest;
    device_ = *d;
  }
  // This executable again as rank `rank` of 2 of the running test; its output to `log`.
  static pid_t spawn_rank(int rank, int port, const std::string& out, const std::string& log) {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    egowam::testing::RankLaunch launch;
    launch.program = "/proc/self/exe";
    launch.args = {std::string("--gtest_filter=") + test->test_suite_name() + "." + test->name()};
    launch.rank = rank;
    launch.port = port;
    launch.env = {"EGOWAM_GROUP_OUT=" + out};
    launch.log = log;
    launch.stdout_to_log = true;
    return egowam::testing::spawn_rank(launch);
  }
  // The exit code of `pid` within `seconds`: 128 + the signal that killed it, -1 past the time.
  static int exit_code(pid_t pid, double seconds) {
    const int status = egowam::testing::wait_for(pid, seconds);
    if (status == -1) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  torch::Device device_{torch::kCPU};
};

// Two ranks: after the broadcast both hold rank 0's weights bit for bit; both averages are the
// mean of the two ranks' own gradients and the same bits on both ranks, with the buckets started
// inside the backward or after it.
TEST_F(GroupOnDevice, TwoRanksBroadcastTheWeightsAndAverageTheGradients) {
  if (const char* out = std::getenv("EGOWAM_GROUP_OUT")) {  // a rank
    run_rank(device_, out);
    return;
  }
  const std::string out = (stdfs::temp_directory_path() / "group").string();
  stdfs::create_directories(out);
  const int port = egowam::testing::free_loopback_port();
  const pid_t first = spawn_rank(0, port, out, out + "/rank0.log");
  const pid_t second = spawn_rank(1, port, out, out + "/rank1.log");
  const int rc0 = exit_code(first, 240), rc1 = exit_code(second, 240);
  ASSERT_EQ(rc0, 0) << fs::read_text(out + "/rank0.log");
  ASSERT_EQ(rc1, 0) << fs::read_text(out + "/rank1.log");
  std::vector<torch::Tensor> r0, r1;
  torch::load(r0, out + "/rank0.pt");
  torch::load(r1, out + "/rank1.pt");
  ASSERT_EQ(r0.size(), 5u);
  ASSERT_EQ(r1.size(), 5u);
  EXPECT_TRUE(torch::equal(r0[0], r1[0])) << "the weights after the broadcast";
  const auto mean = (r0[1] + r1[1]) / 2;
  const double scale = mean.abs().max().item<double>();
  ASSERT_GT(scale, 0);
  EXPECT_FALSE(torch::allclose(r0[1], r1[1])) << "the ranks' own gradients should differ (other samples)";
  for (int i : {2, 3}) {
    const char* how = i == 2 ? "started inside the backward" : "started after it";
    EXPECT_TRUE(torch::equal(r0[static_cast<size_t>(i)], r1[static_cast<size_t>(i)])) << how;
    EXPECT_LT((r0[static_cast<size_t>(i)] - mean).abs().max().item<double>(), 1e-5 * scale) << how;
  }
  const auto counts = r0[4];
  EXPECT_GT(counts[1].item<int64_t>(), 1) << "several buckets";
  EXPECT_GT(counts[0].item<int64_t>(), 0) << "none started inside the backward";
  std::cout << "[ ranks    ] " << (ranks_on_nccl() && device_.is_cuda() ? "NCCL, a GPU each" : "Gloo, one device")
            << "; " << counts[0].item<int64_t>() << " of " << counts[1].item<int64_t>()
            << " buckets started inside the backward\n";
}

// A group of one on NCCL (a build with NCCL, on a GPU): the collectives on CUDA tensors run and
// leave a lone rank's values as they are; the gradient average is its own gradient.
TEST_F(GroupOnDevice, AGroupOfOneRunsOnNccl) {
  if (!device_.is_cuda()) GTEST_SKIP() << "NCCL needs a CUDA device";
  if (!nccl_available()) GTEST_SKIP() << "this build has no ProcessGroupNCCL (EGOWAM_NCCL, src/train/sources.cmake)";
  WorldInfo world;
  world.master_port = egowam::testing::free_loopback_port();
  ProcessGroup group(world, std::chrono::seconds(60), /*nccl=*/true);
  auto x = torch::arange(1000, torch::TensorOptions().dtype(torch::kFloat).device(device_));
  const auto before = x.clone();
  group.all_reduce_sum(x, "a sum");
  group.broadcast({x}, "a broadcast");
  EXPECT_TRUE(torch::equal(x, before));
  const auto m = model::testing::smoke_model("none");
  model::Wam wam(m);
  wam->to(device_);
  torch::optim::AdamW adam(wam->parameters(), torch::optim::AdamWOptions(1e-3));
  model::FlatAdamW flat(adam);
  const auto batches = rank_batches(m, 0, device_);
  flat.zero_grad();
  wam->loss(batches).at("total").backward();
  flat.bind();
  const auto own = flat.flat_grad().clone();
  GradientAverager averager(group, flat.flat_grad(), flat.trained(), 64 << 10, /*overlap=*/false);
  averager.finish();
  EXPECT_TRUE(torch::equal(flat.flat_grad(), own));
}

}  // namespace
}  // namespace egowam::train
