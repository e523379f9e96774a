// The `config` verb through the binary: a resolved preset is printed; a value the trainer or
// the model would refuse is refused here too, in one line that names the override rather than
// blaming the preset file; an unknown key is a usage error (exit 2).
#include <gtest/gtest.h>

#include <string>

#include "shell.h"

namespace egowam {
namespace {

std::pair<int, std::string> egowam_config(const std::string& args) {
  return testing::run_command(std::string(EGOWAM_BINARY) + " config " + args);
}

TEST(ConfigVerb, PrintsAResolvedPresetAndRefusesWhatTrainingWould) {
  auto [rc, out] = egowam_config("sim-small train.steps=7");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("steps: 7"), std::string::npos) << out;

  std::tie(rc, out) = egowam_config("sim-small train.steps=-1");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("sim-small.yaml with train.steps=-1: config key 'train.steps' = -1 must be positive"), std::string::npos) << out;
  EXPECT_EQ(out.find('\n'), out.size() - 1) << out;  // one line

  std::tie(rc, out) = egowam_config("sim-small model.loss_weighting=bogus");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("with model.loss_weighting=bogus: config key 'model.loss_weighting' = 'bogus'"), std::string::npos)
      << out;

  std::tie(rc, out) = egowam_config("sim-small train.stepz=3");
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("did you mean 'train.steps'?"), std::string::npos) << out;

  std::tie(rc, out) = egowam_config("model/smoke");  // a section file alone prints as it is
  EXPECT_EQ(rc, 0) << out;
}

// `config --doc` prints the option tables: one row per setting with its type, default, bound and
// doc line; a prefix narrows it, and a prefix no key has is a one-line error.
TEST(ConfigVerb, DocPrintsTheOptionTables) {
  auto [rc, out] = egowam_config("--doc");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("| `model.trunk.drop_path` | float | 0 | in [0, 1) | stochastic depth at the last block |"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("| `model.vision.ego_encoder` | string | resnet | resnet \\| dino |"), std::string::npos) << out;
  std::tie(rc, out) = egowam_config("--doc model.trunk");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("`model.trunk.width`"), std::string::npos) << out;
  EXPECT_EQ(out.find("`model.vision."), std::string::npos) << out;
  std::tie(rc, out) = egowam_config("--doc model.trunkk");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("no config key starts with 'model.trunkk'"), std::string::npos) << out;
}

// Issue 46: `--threads 4096` ran for minutes and 100000 never finished; a count above 8 x the
// cores is now a one-line error before any thread starts.
TEST(ConfigVerb, AThreadCountFarAboveTheCoresIsRefused) {
  for (const char* threads : {"4096", "100000", "-3"}) {
    auto [rc, out] = testing::run_command(std::string(EGOWAM_BINARY) + " --threads " + threads + " config smoke");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find(std::string("--threads = ") + threads + " must be in [0, "), std::string::npos) << out;
    EXPECT_EQ(out.find('\n'), out.size() - 1) << out;
  }
  auto [rc, out] = testing::run_command(std::string(EGOWAM_BINARY) + " --threads 2 config smoke");
  EXPECT_EQ(rc, 0) << out;
}

}  // namespace
}  // namespace egowam
