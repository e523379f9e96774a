// The runtime calls backed by LibTorch (library egowam_core_torch).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "egowam/core/runtime.h"

namespace egowam {
namespace {

TEST(ConfigureRuntime, SetsTheRequestedThreadCount) {
  EXPECT_EQ(configure_runtime(1), 1);
  EXPECT_EQ(runtime_threads(), 1);
  EXPECT_GE(configure_runtime(0), 1);
  EXPECT_EQ(runtime_threads(), resolve_workers(0));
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

}  // namespace
}  // namespace egowam
