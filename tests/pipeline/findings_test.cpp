#include "egowam/pipeline/study_findings.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "egowam/core/error.h"

namespace egowam::pipeline {
namespace {

// A summary whose 95 % score interval is [lo, hi].
nlohmann::json summary(double lo, double hi) { return {{"score_ci95", {lo, hi}}}; }

ArmSummaries arm(const std::string& name, const std::map<std::string, nlohmann::json>& split) {
  for (const auto& a : study_arms("all"))
    if (a.name == name) return {a, split};
  ADD_FAILURE() << "no arm " << name;
  return {};
}

bool has_line(const std::vector<std::string>& lines, const std::string& text) {
  return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l == text; });
}

TEST(CompareIntervals, SeparatesOnlyWhenTheIntervalsDoNotOverlap) {
  EXPECT_EQ(compare_intervals(summary(0.5, 0.7), summary(0.1, 0.4)), "supports");
  EXPECT_EQ(compare_intervals(summary(0.1, 0.4), summary(0.5, 0.7)), "contradicts");
  EXPECT_EQ(compare_intervals(summary(0.3, 0.6), summary(0.5, 0.7)), "cannot separate");
}

TEST(StudyFindings, WamVersusBcAndTheRelabelControlAreJudgedPerSplit) {
  const std::vector<ArmSummaries> arms = {
      arm("bc_robot", {{"id", summary(0.4, 0.55)}, {"ood", summary(0.1, 0.2)}}),
      arm("bc_relabel", {{"id", summary(0.1, 0.3)}, {"ood", summary(0.15, 0.3)}}),
      arm("bc_wild", {{"id", summary(0.3, 0.5)}, {"ood", summary(0.1, 0.3)}}),
      arm("wam_flow3d_wild", {{"id", summary(0.6, 0.8)}, {"ood", summary(0.0, 0.05)}}),
  };
  const auto lines = study_findings(arms, {"id", "ood"});
  EXPECT_TRUE(has_line(lines, "id: WAM co-training beats BC co-training with wild human data (WAM-3D-Flow + wild "
                              "human vs BC + wild): supports."));
  EXPECT_TRUE(has_line(lines, "ood: WAM co-training beats BC co-training with wild human data (WAM-3D-Flow + wild "
                              "human vs BC + wild): contradicts."));
  EXPECT_TRUE(has_line(lines, "id (control, not a paper finding): co-training with relabelled robot data (zero "
                              "embodiment gap) is not below robot-only BC: FAILS (relabel below robot-only on "
                              "non-overlapping intervals: the co-training machinery itself is wrong)."));
  EXPECT_TRUE(has_line(lines, "ood (control, not a paper finding): co-training with relabelled robot data (zero "
                              "embodiment gap) is not below robot-only BC: holds (cannot separate)."));
  EXPECT_TRUE(has_line(lines, "3D flow strongest ID (among the wild co-trained arms): supports."));
  EXPECT_TRUE(has_line(lines, "id (not a paper finding): wild co-trained arms above robot-only BC: WAM-3D-Flow + wild "
                              "human; below it: none."));
  EXPECT_TRUE(has_line(lines, "ood (not a paper finding): wild co-trained arms above robot-only BC: none; below it: "
                              "WAM-3D-Flow + wild human."));
  // Arms that did not run give no finding about them.
  for (const auto& l : lines) {
    EXPECT_EQ(l.find("DINO"), std::string::npos) << l;
    EXPECT_EQ(l.find("unaligned"), std::string::npos) << l;
  }
}

TEST(StudyFindings, StrongestIsContradictedByAnArmAboveIt) {
  const std::vector<ArmSummaries> arms = {
      arm("bc_wild", {{"id", summary(0.1, 0.2)}}),
      arm("wam_dino_wild", {{"id", summary(0.7, 0.9)}}),
      arm("wam_flow3d_wild", {{"id", summary(0.3, 0.5)}}),
  };
  const auto lines = study_findings(arms, {"id"});
  EXPECT_TRUE(has_line(lines, "3D flow strongest ID (among the wild co-trained arms): contradicts (WAM-DINO + wild "
                              "human above)."));
}

TEST(Study, UnknownArmIsAnErrorListingTheArms) {
  try {
    study_arms("bc_robot,wam_sparkles");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wam_sparkles"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("wam_flow3d_wild"), std::string::npos);
  }
  EXPECT_EQ(study_arms("core").size(), 11u);
  EXPECT_EQ(study_arms("all").size(), 18u);
}

}  // namespace
}  // namespace egowam::pipeline
