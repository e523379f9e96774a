#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>

#include "egowam/core/runtime.h"
#include "egowam/pipeline/info.h"

namespace egowam::pipeline {
namespace {

TEST(BuildInfo, NamesTheLibrariesThisProcessRunsOn) {
  const nlohmann::json info = build_info();
  EXPECT_EQ(info.at("libtorch"), TORCH_VERSION);
  EXPECT_EQ(info.at("threads"), runtime_threads());
  // The BLAS LibTorch calls, as a file that exists (the alternative's link resolved).
  const std::string blas = info.at("blas");
  EXPECT_TRUE(std::filesystem::exists(blas)) << blas;
  EXPECT_FALSE(std::filesystem::is_symlink(blas)) << blas;
  const std::string renderer = info.at("renderer");
  EXPECT_TRUE(renderer.rfind("osmesa: ", 0) == 0 || renderer.rfind("egl: ", 0) == 0) << renderer;
  EXPECT_EQ(info.at("cuda").get<std::string>().find("device(s)") != std::string::npos, torch::cuda::is_available());
  const std::string text = format_info(info);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 14) << text;  // 11 libraries, 3 kernel seams
  EXPECT_NE(text.find("renderer  " + renderer + "\n"), std::string::npos) << text;
  // The kernel seams, the default selection starred.
  EXPECT_NE(text.find("dense     auto*, blas, onednn, gemm"), std::string::npos) << text;
  EXPECT_NE(text.find("attention heads*, torch\n"), std::string::npos) << text;
  EXPECT_NE(text.find("inference auto*, per-op, per-task\n"), std::string::npos) << text;
  EXPECT_EQ(info.at("kernels").at("dense").size(), 4u);
}

}  // namespace
}  // namespace egowam::pipeline
