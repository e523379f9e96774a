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
#include "egowam/sim/renderer.h"

namespace egowam::eval {
namespace {

namespace stdfs = std::filesystem;

// An untrained WAM of `config` with unit normaliser ranges, as a checkpoint folder.
void save_untrained_checkpoint(const std::string& dir, const Config& config) {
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
}

// Issue 15, finding 10: eval at an image size other than the training size is refused
// before any rollout, naming the checkpoint and both sizes (the policy would otherwise
// resample every frame to a size it never saw).
TEST(Evaluate, AnImageSizeOtherThanTheTrainingSizeIsRefused) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_rollout_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  Config config = model::testing::smoke_config("none");
  config.apply_override("model.image_size=[32, 32]");
  save_untrained_checkpoint(dir, config);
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

// The renderer of each training folder's collect.json, by embodiment and folder; folders
// without one (imported data, older collections, moved away) are left out.
TEST(TrainingRenderers, ReadTheCollectionRecordOfEveryTrainingFolder) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_renderers_test_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  for (const char* name : {"a", "b", "c"}) fs::ensure_dir(fs::join(dir, name));
  fs::write_text_atomic(fs::join(dir, "a/collect.json"), R"({"renderer": "egl: a GPU", "episodes": 3})");
  fs::write_text_atomic(fs::join(dir, "c/collect.json"), R"({"episodes": 3})");
  Config config = model::testing::smoke_config("none");
  config.apply_overrides({"train.data.robot=" + fs::join(dir, "a"),
                          "train.data.human=[" + fs::join(dir, "b") + ", " + fs::join(dir, "c") + ", " +
                              fs::join(dir, "missing") + "]"});
  const auto renderers = training_renderers(config);
  EXPECT_EQ(renderers, (std::map<std::string, std::string>{{"robot: " + fs::join(dir, "a"), "egl: a GPU"}}));
  stdfs::remove_all(dir);
}

// A policy trained on another renderer's images is evaluated with a warning naming both, and
// the evaluation records what drew the training images.
TEST(Evaluate, ImagesOfAnotherRendererAreNamedAndRecorded) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_rollout_renderer_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  fs::ensure_dir(fs::join(dir, "data"));
  fs::write_text_atomic(fs::join(dir, "data/collect.json"), R"({"renderer": "egl: a GPU of another machine"})");
  Config config = model::testing::smoke_config("none");
  config.apply_overrides({"model.image_size=[64, 64]", "train.data.robot=" + fs::join(dir, "data")});
  const std::string checkpoint = fs::join(dir, "checkpoint");
  save_untrained_checkpoint(checkpoint, config);
  EvalOptions options;
  options.episodes = 1;
  options.max_duration_s = 1.0;
  options.videos = 0;
  testing::internal::CaptureStderr();
  const auto summary = evaluate(checkpoint, options, fs::join(dir, "eval"));
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("trained on images drawn by 'egl: a GPU of another machine' (robot: " + fs::join(dir, "data") +
                     "); this evaluation draws them with '" + sim::render_platform() + "'"),
            std::string::npos)
      << log;
  const auto recorded = nlohmann::json::parse(fs::read_text(fs::join(dir, "eval/summary.json")));
  EXPECT_EQ(recorded["training_renderers"]["robot: " + fs::join(dir, "data")], "egl: a GPU of another machine");
  EXPECT_EQ(summary.training_renderers.size(), 1u);
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::eval
