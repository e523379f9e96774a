#include "egowam/train/run_dir.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/train/distributed.h"
#include "egowam/train/provenance.h"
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

// train.dist.backend: a name it does not know, NCCL for CPU tensors, or NCCL in a build without
// it are config errors naming the key; auto is the default and gloo is taken on the CPU.
TEST(TrainerOptions, TheDistributedBackendIsCheckedAgainstTheDeviceAndTheBuild) {
  const auto error_of = [](const std::vector<std::string>& overrides) -> std::string {
    Config c = Config::load("smoke");
    for (const auto& o : overrides) c.apply_override(o);
    try {
      TrainerOptions::from_config(c);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(TrainerOptions::from_config(Config::load("smoke")).dist_backend, "auto");
  EXPECT_EQ(error_of({"train.dist.backend=gloo"}), "");
  EXPECT_NE(error_of({"train.dist.backend=mpi"}).find("train.dist.backend = 'mpi' (auto | gloo | nccl)"),
            std::string::npos);
  EXPECT_NE(error_of({"train.dist.backend=nccl", "train.device=cpu"}).find("needs train.device cuda"),
            std::string::npos);
  const std::string on_cuda = error_of({"train.dist.backend=nccl", "train.device=cuda"});
  if (nccl_available())
    EXPECT_EQ(on_cuda, "");
  else
    EXPECT_NE(on_cuda.find("this build has no ProcessGroupNCCL"), std::string::npos) << on_cuda;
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

// A large file's hash is kept between calls (a study asks for a checkpoint's several times),
// but never past a change: a replacement by rename (a checkpoint save) and an in-place
// rewrite of the same size each give the new content's hash.
TEST_F(RunDirTest, AFileFingerprintFollowsEveryChangeOfTheFile) {
  const std::string path = fs::join(dir_, "weights.safetensors");
  std::string bytes(std::size_t{64} << 20, 'a');  // from this size the hash is kept
  fs::write_text_atomic(path, bytes);
  const std::string first = file_fingerprint(path);
  EXPECT_EQ(file_fingerprint(path), first);
  bytes[12345] = 'b';
  fs::write_text_atomic(path, bytes);
  const std::string renamed = file_fingerprint(path);
  EXPECT_NE(renamed, first);
  bytes[12345] = 'c';
  usleep(20000);  // past the file system clock's tick
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(12345);
    f.put('c');
  }
  const std::string rewritten = file_fingerprint(path);
  EXPECT_NE(rewritten, renamed);
  EXPECT_EQ(rewritten, fs::hash_hex(bytes.data(), bytes.size()));
}

}  // namespace
}  // namespace egowam::train
