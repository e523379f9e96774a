#include "egowam/run/run_dir.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::run {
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

// --checkpoint accepts a run folder, its checkpoints/ and checkpoints/latest as its latest
// checkpoint; a checkpoint folder and anything unknown pass unchanged.
TEST_F(RunDirTest, ACheckpointMayBeNamedByItsRunOrItsLatestMarker) {
  make_step(5);
  make_step(10);
  mark_latest(dir_, 10);
  const std::string newest = fs::join(checkpoints_dir(dir_), "step_0000010");
  const std::string older = fs::join(checkpoints_dir(dir_), "step_0000005");
  fs::write_text_atomic(fs::join(older, "config.yaml"), "seed: 1\n");
  fs::write_text_atomic(fs::join(dir_, "config.yaml"), "seed: 1\n");  // a run folder has one too
  for (const std::string& as : {dir_, dir_ + "/", checkpoints_dir(dir_), checkpoints_dir(dir_) + "/",
                                fs::join(checkpoints_dir(dir_), "latest")})
    EXPECT_EQ(resolve_checkpoint(as), newest) << as;
  EXPECT_EQ(resolve_checkpoint(older), older);  // a checkpoint folder itself
  const std::string elsewhere = fs::join(dir_, "not_a_run");
  EXPECT_EQ(resolve_checkpoint(elsewhere), elsewhere);
  mark_latest(dir_, 20);  // a marker naming a missing folder: the error names it
  try {
    resolve_checkpoint(dir_);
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

// Issue 15, finding 8: a second writer of a run folder is refused while the first holds it,
// and the lock is free again once the first is done.
TEST_F(RunDirTest, ASecondWriterIsRefusedWhileTheFirstHoldsTheLock) {
  {
    RunLock first(dir_);
    try {
      RunLock second(dir_);
      FAIL() << "expected the second lock to be refused";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("another egowam process"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(dir_), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(RunLock again(dir_));
}

// Issue 15, finding 9: temporaries of a dead writer (nested ones too) are removed; a live
// writer's are kept.
TEST_F(RunDirTest, TemporariesOfDeadWritersAreCleaned) {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  waitpid(child, &status, 0);  // `child` is now a pid with no process
  const std::string dead = std::to_string(child), alive = std::to_string(getppid());
  const std::string ckpts = checkpoints_dir(dir_);
  fs::ensure_dir(fs::join(ckpts, "step_0000003.tmp-" + dead + "-0.tmp-" + dead + "-1"));
  fs::ensure_dir(fs::join(ckpts, "step_0000006.tmp-" + dead + "-2"));
  fs::write_text_atomic(fs::join(dir_, "keep.txt"), "x");
  std::ofstream(fs::join(dir_, "config.yaml.tmp-" + dead + "-3")) << "half";
  std::ofstream(fs::join(dir_, "stats.json.tmp-" + alive + "-0")) << "in progress";
  make_step(3);
  EXPECT_EQ(clean_run_temporaries(dir_), 3);
  EXPECT_TRUE(fs::exists(fs::join(dir_, "stats.json.tmp-" + alive + "-0")));
  EXPECT_TRUE(fs::exists(fs::join(dir_, "keep.txt")));
  EXPECT_TRUE(fs::is_directory(fs::join(ckpts, "step_0000003")));
  int left = 0;
  for (const auto& entry : stdfs::directory_iterator(ckpts)) left += entry.path().filename().string().find(".tmp-") != std::string::npos;
  EXPECT_EQ(left, 0);
}

}  // namespace
}  // namespace egowam::run
