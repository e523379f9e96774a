#include "egowam/train/run_dir.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/train/trainer.h"

namespace egowam::train {
namespace {

namespace stdfs = std::filesystem;

class RunDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (stdfs::temp_directory_path() / ("egowam_run_dir_test_" + std::to_string(getpid()))).string();
    stdfs::remove_all(dir_);
    fs::ensure_dir(checkpoints_dir(dir_));
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  void make_step(int64_t step) { fs::ensure_dir(fs::join(checkpoints_dir(dir_), step_name(step))); }
  std::string dir_;
};

TEST_F(RunDirTest, StepNamesAreZeroPaddedSoNameOrderIsStepOrder) {
  EXPECT_EQ(step_name(42), "step_0000042");
  EXPECT_LT(step_name(999), step_name(1000));
}

TEST_F(RunDirTest, LatestNamesTheNewestCompleteCheckpoint) {
  EXPECT_EQ(latest_step(dir_), -1);
  EXPECT_THROW(latest_checkpoint(dir_), Error);
  make_step(10);
  mark_latest(dir_, 10);
  EXPECT_EQ(latest_step(dir_), 10);
  EXPECT_EQ(latest_checkpoint(dir_), fs::join(checkpoints_dir(dir_), "step_0000010"));
  // A marker naming a folder that is gone: no step, and a clear error for a resume.
  mark_latest(dir_, 20);
  EXPECT_EQ(latest_step(dir_), -1);
  try {
    latest_checkpoint(dir_);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("step_0000020"), std::string::npos) << e.what();
  }
}

TEST_F(RunDirTest, PruningKeepsTheNewestAndNeverTheMarkedOne) {
  for (int64_t s : {3, 6, 9, 12}) make_step(s);
  fs::ensure_dir(fs::join(checkpoints_dir(dir_), "step_0000015.tmp-1"));  // an unfinished write
  mark_latest(dir_, 12);
  prune_checkpoints(dir_, 2);
  EXPECT_FALSE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000003")));
  EXPECT_FALSE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000006")));
  EXPECT_TRUE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000009")));
  EXPECT_TRUE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000012")));
  EXPECT_TRUE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000015.tmp-1")));
  EXPECT_THROW(prune_checkpoints(dir_, 0), Error);
  EXPECT_TRUE(fs::exists(fs::join(checkpoints_dir(dir_), "step_0000012")));
}

// train.keep_checkpoints = 0 would delete the checkpoint a run just wrote: a config error.
TEST(TrainerOptions, KeepingNoCheckpointIsAConfigError) {
  Config c = Config::load("smoke");
  c.apply_override("train.keep_checkpoints=0");
  try {
    TrainerOptions::from_config(c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("train.keep_checkpoints = 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace egowam::train
