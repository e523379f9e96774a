#include "egowam/eval/rollout.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "../model/fixture.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/data/stats.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"

namespace egowam::eval {
namespace {

namespace stdfs = std::filesystem;

// Issue 15, finding 10: eval at an image size other than the training size is refused
// before any rollout, naming the checkpoint and both sizes (the policy would otherwise
// resample every frame to a size it never saw).
TEST(Evaluate, AnImageSizeOtherThanTheTrainingSizeIsRefused) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_rollout_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  Config config = model::testing::smoke_config("none");
  config.apply_override("model.image_size=[32, 32]");
  const auto m = model::ModelConfig::from_config(config);
  model::Wam wam(m);
  data::NormalizerStats stats;
  for (const auto& e : m.embodiments) {
    data::QuantileRange action, proprio;
    action.q01.assign(static_cast<size_t>(m.action_dim), -1.0);
    action.q99.assign(static_cast<size_t>(m.action_dim), 1.0);
    proprio.q01.assign(static_cast<size_t>(e.proprio_dim), -1.0);
    proprio.q99.assign(static_cast<size_t>(e.proprio_dim), 1.0);
    stats.ranges[e.name]["action"] = action;
    stats.ranges[e.name]["proprio"] = proprio;
  }
  model::save_checkpoint(dir, *wam, config, stats);
  EvalOptions options;
  options.episodes = 1;
  options.image_size = 64;
  try {
    evaluate(dir, options, fs::join(dir, "eval"));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(dir), std::string::npos) << message;
    EXPECT_NE(message.find("32x32"), std::string::npos) << message;
    EXPECT_NE(message.find("--image-size is 64"), std::string::npos) << message;
  }
  EXPECT_FALSE(fs::exists(fs::join(dir, "eval")));
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::eval
