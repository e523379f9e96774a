// An imported Aria human episode and a simulator robot episode train together.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "egowam/core/config.h"
#include "egowam/core/fs.h"
#include "egowam/importers/aria_import.h"
#include "egowam/sim/collect.h"
#include "egowam/train/metrics_log.h"
#include "egowam/train/trainer.h"
#include "importers/synthetic_aria.h"

namespace egowam::importers {

using namespace io;          // the episode store and datasets the imports write
using namespace io::import;  // the formats they read
namespace {

namespace stdfs = std::filesystem;

TEST(ImportedHumanData, TrainsInOneCoTrainingStepWithSimulatorRobotData) {
  const std::string dir = (stdfs::temp_directory_path() / ("egowam_cotrain_" + std::to_string(getpid()))).string();
  stdfs::remove_all(dir);
  testing::SyntheticAria recording;
  recording.write(fs::join(dir, "aria"));
  AriaImportOptions aria;
  aria.mps_dir = fs::join(dir, "aria/mps");
  aria.frames = fs::join(dir, "aria/frames");
  aria.out = fs::join(dir, "human");
  aria.width = aria.height = 64;  // the model's image size
  aria.episode_length_s = 10;
  import_aria(aria);

  sim::CollectOptions robot;
  robot.embodiment = "robot";
  robot.episodes = 1;
  robot.out = fs::join(dir, "robot");
  robot.record.tracks.num_points = 0;
  sim::collect(robot);

  Config config = Config::load("smoke");
  config.apply_overrides({"train.data.robot=" + robot.out, "train.data.human=" + aria.out, "train.steps=2",
                          "train.log_every=1", "train.batch.robot=2", "train.batch.human=2"});
  train::TrainResult result = train::train(config, fs::join(dir, "run"));
  ASSERT_EQ(result.total_loss.size(), 2u);
  auto table = train::read_metrics_csv(fs::join(dir, "run/metrics.csv"));
  for (const char* term : {"action/human", "action/robot"}) {
    ASSERT_EQ(table.at(term).size(), 2u);
    EXPECT_TRUE(std::isfinite(table.at(term)[1]) && table.at(term)[1] > 0) << term;
  }
  stdfs::remove_all(dir);
}

}  // namespace
}  // namespace egowam::importers
