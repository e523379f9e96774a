// The runtime calls backed by LibTorch (library egowam_core_torch).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <malloc.h>

#include <cstdlib>

#include "egowam/core/allocator.h"
#include "egowam/core/device.h"
#include "egowam/core/error.h"
#include "egowam/core/runtime.h"
#include "error_message.h"

namespace egowam {
namespace {

TEST(ConfigureRuntime, SetsTheRequestedThreadCount) {
  EXPECT_EQ(configure_runtime(1), 1);
  EXPECT_EQ(runtime_threads(), 1);
  EXPECT_GE(configure_runtime(0), 1);
  EXPECT_EQ(runtime_threads(), resolve_workers(0));
}

// After configure_runtime the heap keeps blocks below 32 MiB in the process instead of mapping
// each with mmap (glibc's default threshold starts at 128 KiB), unless the environment says otherwise.
TEST(ConfigureRuntime, TunesTheAllocatorOnce) {
  if (std::getenv("EGOWAM_MALLOC") || std::getenv("MALLOC_MMAP_THRESHOLD_")) GTEST_SKIP() << "heap set by the environment";
  configure_runtime(1);
  const size_t mapped = mallinfo2().hblkhd;
  void* block = std::malloc(8 << 20);
  ASSERT_NE(block, nullptr);
  static_cast<volatile char*>(block)[0] = 1;
  EXPECT_LT(mallinfo2().hblkhd, mapped + (8u << 20)) << "an 8 MiB block was mmapped";
  std::free(block);
  const std::string first = tune_allocator();
  EXPECT_NE(first.find("mmap threshold 33554432"), std::string::npos) << first;
  EXPECT_EQ(tune_allocator(), first);
}

TEST(SeedTorch, TheSameSeedDrawsTheSameNumbers) {
  seed_torch(7);
  const torch::Tensor a = torch::randn({16});
  seed_torch(7);
  const torch::Tensor b = torch::randn({16});
  seed_torch(8);
  const torch::Tensor c = torch::randn({16});
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::equal(a, c));
}

std::string device_error(const std::string& spec) {
  return testing::error_of([&] { parse_device(spec, "--device"); });
}

TEST(ParseDevice, NamesTheSpecAndWhatIsWrong) {
  EXPECT_TRUE(parse_device("cpu", "--device").is_cpu());
  for (const char* bad : {"gpu", "cuda:", "cuda:x", "cuda:-1", "CPU", ""})
    EXPECT_NE(device_error(bad).find(std::string("--device = '") + bad + "': not a device (cpu | cuda | cuda:N)"),
              std::string::npos)
        << bad << ": " << device_error(bad);
  if (!torch::cuda::is_available()) {
    for (const char* cuda : {"cuda", "cuda:1"})
      EXPECT_NE(device_error(cuda).find("this LibTorch has no CUDA device"), std::string::npos) << device_error(cuda);
  } else {
    EXPECT_TRUE(parse_device("cuda", "--device").is_cuda());
    EXPECT_NE(device_error("cuda:1000").find("device 1000 of"), std::string::npos);
  }
}

// Which GPU a rank takes, for any count of visible devices (no GPU needed).
TEST(ParseDevice, EachLocalRankTakesItsOwnGpu) {
  EXPECT_EQ(cuda_device_index("cuda", "train.device", 0, 4, false), 0);
  EXPECT_EQ(cuda_device_index("cuda", "train.device", 3, 4, false), 3);
  EXPECT_EQ(cuda_device_index("cuda", "train.device", 0, 1, false), 0);
  EXPECT_EQ(cuda_device_index("cuda", "train.device", 5, 1, true), 0);  // each rank sees only its own GPU
  EXPECT_EQ(cuda_device_index("cuda:2", "train.device", 0, 4, false), 2);
  EXPECT_EQ(cuda_device_index("cuda:2", "train.device", 3, 4, false), 2);  // named: every rank on it
  const auto error = [](int local_rank, int count, const std::string& spec = "cuda") {
    return testing::error_of([&] { cuda_device_index(spec, "train.device", local_rank, count, false); });
  };
  // Two ranks and one GPU that no launcher bound: they would share it (NCCL refuses at the
  // parameter broadcast), so the second one stops at its start.
  EXPECT_NE(error(1, 1).find("local rank 1 has no GPU of its own: this process sees 1 CUDA device(s)"), std::string::npos)
      << error(1, 1);
  EXPECT_NE(error(2, 2).find("train.device = 'cuda': local rank 2 has no GPU of its own: this process sees 2 CUDA "
                             "device(s); start at most 2 ranks on this node"),
            std::string::npos)
      << error(2, 2);
  EXPECT_NE(error(0, 2, "cuda:2").find("train.device = 'cuda:2': device 2 of 2 CUDA device(s)"), std::string::npos)
      << error(0, 2, "cuda:2");
  EXPECT_NE(error(0, 2, "cuda:x").find("not a device"), std::string::npos);
}

}  // namespace
}  // namespace egowam
