// TrainerOptions::from_config: the trainer's settings that are config errors.
#include <gtest/gtest.h>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/train/distributed.h"
#include "egowam/train/trainer.h"

namespace egowam::train {
namespace {

// train.keep_checkpoints = 0 would delete the checkpoint a run just wrote: a config error.
TEST(TrainerOptions, KeepingNoCheckpointIsAConfigError) {
  Config c = Config::load("smoke");
  c.apply_override("train.keep_checkpoints=0");
  try {
    TrainerOptions::from_config(c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("config key 'train.keep_checkpoints' = 0 must be >= 1"), std::string::npos) << e.what();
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
  EXPECT_NE(error_of({"train.dist.backend=mpi"}).find("config key 'train.dist.backend' = mpi must be auto | gloo | nccl"),
            std::string::npos);
  EXPECT_NE(error_of({"train.dist.backend=nccl", "train.device=cpu"}).find("needs train.device cuda"),
            std::string::npos);
  const std::string on_cuda = error_of({"train.dist.backend=nccl", "train.device=cuda"});
  if (nccl_available())
    EXPECT_EQ(on_cuda, "");
  else
    EXPECT_NE(on_cuda.find("this build has no ProcessGroupNCCL"), std::string::npos) << on_cuda;
}

}  // namespace
}  // namespace egowam::train
