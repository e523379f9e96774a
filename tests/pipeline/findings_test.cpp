#include "egowam/pipeline/study_findings.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "egowam/core/error.h"

namespace egowam::pipeline {
namespace {

StudyArm arm(const std::string& name) {
  for (const auto& a : study_arms("all"))
    if (a.name == name) return a;
  ADD_FAILURE() << "no arm " << name;
  return {};
}

// An arm whose seed s succeeds on the episodes e < rate[s] * E (scores equal to successes).
ArmOutcomes outcomes(const std::string& name, const std::vector<double>& rates, int episodes,
                     const std::string& split = "id") {
  ArmOutcomes a;
  a.arm = arm(name);
  for (double r : rates) {
    std::vector<double> row(episodes, 0.0);
    const long k = std::lround(r * episodes);
    for (int e = 0; e < episodes; ++e) row[e] = e < k ? 1.0 : 0.0;
    a.success[split].push_back(row);
    a.score[split].push_back(row);
  }
  return a;
}

const ComparisonRow& row_of(const std::vector<ComparisonRow>& rows, const std::string& a, const std::string& b) {
  auto it = std::find_if(rows.begin(), rows.end(),
                         [&](const ComparisonRow& r) { return r.comparison.a == a && r.comparison.b == b; });
  EXPECT_NE(it, rows.end()) << a << " vs " << b;
  return *it;
}

const PrimaryComparison kPrimary{"wam_flow3d_wild", "bc_wild", "id", 0.08, 0.05};

TEST(StudyFindings, ThePrimaryComesFirstAndIsTestedAloneTheRestAreHolmAdjusted) {
  // WAM well above BC + wild on every seed; robot-only BC level with BC + wild.
  const std::vector<ArmOutcomes> arms = {
      outcomes("bc_robot", {0.40, 0.30, 0.50, 0.40, 0.35, 0.45}, 100),
      outcomes("bc_wild", {0.40, 0.30, 0.50, 0.40, 0.35, 0.45}, 100),
      outcomes("wam_flow3d_wild", {0.60, 0.55, 0.70, 0.62, 0.58, 0.66}, 100),
  };
  const auto rows = compare_arms(arms, study_comparisons({arm("bc_robot"), arm("bc_wild"), arm("wam_flow3d_wild")}),
                                 {"id"}, kPrimary);
  ASSERT_FALSE(rows.empty());
  EXPECT_TRUE(rows.front().primary);
  EXPECT_EQ(rows.front().comparison.a, "wam_flow3d_wild");
  EXPECT_NEAR(rows.front().success.estimate, 0.2183, 1e-3);
  EXPECT_EQ(rows.front().success.seeds, 6);
  EXPECT_EQ(rows.front().success.unit, "seeds");
  EXPECT_DOUBLE_EQ(rows.front().adjusted_p, rows.front().success.p_value);  // alone, unadjusted
  EXPECT_EQ(rows.front().verdict, "reproduced");
  // The identical arms: no effect, p 1.
  const auto& same = row_of(rows, "bc_wild", "bc_robot");
  EXPECT_DOUBLE_EQ(same.success.estimate, 0.0);
  EXPECT_DOUBLE_EQ(same.success.p_value, 1.0);
  EXPECT_EQ(same.verdict, "no effect detected");
  EXPECT_EQ(same.comparison.factor, "wild human data added to BC (a human batch beside the robot's)");
  // Holm over the secondary rows: each adjusted p at least its raw p.
  for (const auto& r : rows) {
    if (!r.primary) {
      EXPECT_GE(r.adjusted_p, r.success.p_value);
    }
  }
}

// Holm over every row but the primary: the adjusted p-values are holm_adjust of the secondary
// rows' raw ones; a primary named in the other order than the comparison table's is turned round.
TEST(StudyFindings, HolmRunsOverTheSecondaryRowsAndAReversedPrimaryIsTurnedRound) {
  const std::vector<ArmOutcomes> arms = {
      outcomes("bc_robot", {0.40, 0.30, 0.50, 0.40}, 100),
      outcomes("bc_robot_cobatch", {0.45, 0.42, 0.52, 0.38}, 100),
      outcomes("bc_wild", {0.30, 0.20, 0.45, 0.35}, 100),
      outcomes("wam_flow3d_wild", {0.50, 0.42, 0.61, 0.52}, 100),
      outcomes("wam_flow3d_robot", {0.41, 0.36, 0.48, 0.30}, 100),
  };
  std::vector<StudyArm> bases;
  for (const auto& a : arms) bases.push_back(a.arm);
  PrimaryComparison reversed = kPrimary;
  std::swap(reversed.a, reversed.b);  // BC + wild minus WAM: the claim's sign flips with it
  for (const auto& primary : {kPrimary, reversed}) {
    const auto rows = compare_arms(arms, study_comparisons(bases), {"id"}, primary);
    ASSERT_GE(rows.size(), 5u);
    ASSERT_TRUE(rows.front().primary);
    EXPECT_EQ(rows.front().comparison.a, primary.a);
    const double sign = primary.a == kPrimary.a ? 1 : -1;
    EXPECT_NEAR(rows.front().success.estimate, sign * 0.1875, 1e-9);
    EXPECT_EQ(rows.front().verdict, "reproduced");
    int primaries = 0;
    std::vector<double> raw;
    for (const auto& r : rows) {
      primaries += (r.comparison.a == kPrimary.a && r.comparison.b == kPrimary.b) ||
                   (r.comparison.a == kPrimary.b && r.comparison.b == kPrimary.a);
      if (!r.primary) raw.push_back(r.success.p_value);
    }
    EXPECT_EQ(primaries, 1);  // tested once, not once per order
    const auto adjusted = eval::holm_adjust(raw);
    size_t i = 0;
    for (const auto& r : rows) {
      if (!r.primary) {
        EXPECT_DOUBLE_EQ(r.adjusted_p, adjusted[i++]) << r.comparison.a << " - " << r.comparison.b;
      }
    }
  }
}

TEST(StudyFindings, ClaimVerdictsFollowTheIntervalAndThePaperEffect) {
  ComparisonRow r;
  r.comparison = {"wam_flow3d_wild", "bc_wild", "factor", +1, "claim"};
  r.success.unit = "seeds";
  r.success.se = 0.03;
  r.success.estimate = 0.05;
  r.success.ci = {-0.02, 0.12};
  r.adjusted_p = 0.2;
  EXPECT_EQ(verdict(r, 0.08, 0.05), "not testable at this power");
  r.success.ci = {-0.02, 0.06};
  EXPECT_EQ(verdict(r, 0.08, 0.05), "below the paper's effect");
  r.success.estimate = -0.1;
  r.success.ci = {-0.18, -0.02};
  r.adjusted_p = 0.01;
  EXPECT_EQ(verdict(r, 0.08, 0.05), "contradicted");
  r.success.estimate = 0.1;
  r.success.ci = {0.02, 0.18};
  EXPECT_EQ(verdict(r, 0.08, 0.05), "reproduced");
  // A claim that predicts a drop: a significant drop reproduces it.
  r.comparison.claim_sign = -1;
  r.success.estimate = -0.1;
  r.success.ci = {-0.18, -0.02};
  EXPECT_EQ(verdict(r, 0.08, 0.05), "reproduced");
  r.comparison.claim_sign = 0;
  EXPECT_EQ(verdict(r, 0.08, 0.05), "effect");
  // One seed, or no spread at all: nothing to judge a claim by.
  r.comparison.claim_sign = +1;
  r.success.estimate = 0.3;
  r.success.ci = {0.2, 0.4};
  r.success.unit = "episodes";
  EXPECT_EQ(verdict(r, 0.08, 0.05), "not testable (one seed)");
  r.success.unit = "seeds";
  r.success.se = 0;
  EXPECT_EQ(verdict(r, 0.08, 0.05), "not testable at this power");
}

TEST(StudyFindings, OneSeedIsAnEpisodeLevelComparisonAndMissingArmsGiveNoRow) {
  const std::vector<ArmOutcomes> arms = {outcomes("bc_wild", {0.3}, 50), outcomes("wam_flow3d_wild", {0.5}, 50)};
  const auto rows = compare_arms(arms, study_comparisons({arm("bc_wild"), arm("wam_flow3d_wild"), arm("bc_robot")}),
                                 {"id", "wide"}, kPrimary);
  ASSERT_EQ(rows.size(), 1u);  // bc_robot has no outcomes, wide none either
  EXPECT_EQ(rows[0].success.unit, "episodes");
  EXPECT_EQ(rows[0].success.episodes, 50);
}

TEST(Study, ArmSelectionsSeedInstancesAndComparisons) {
  try {
    study_arms("bc_robot,wam_sparkles");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wam_sparkles"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("wam_flow3d_wild"), std::string::npos);
  }
  const auto core = study_arms("core");
  EXPECT_EQ(core.size(), 7u);
  EXPECT_EQ(study_arms("all").size(), 20u);
  EXPECT_EQ(study_arms("ablation").size(), 4u);
  // Seeds: primaries get `seeds`, controls `control_seeds`; seed k > 0 is "<arm>_s<k>".
  const auto instances = seed_instances(core, 3, 2);
  int controls = 0;
  for (const auto& a : core) controls += a.control;
  EXPECT_EQ(controls, 4);
  EXPECT_EQ(instances.size(), static_cast<size_t>(3 * 3 + 4 * 2));
  auto find = [&](const std::string& name) {
    return std::find_if(instances.begin(), instances.end(), [&](const StudyArm& a) { return a.name == name; });
  };
  ASSERT_NE(find("bc_wild_s2"), instances.end());
  EXPECT_EQ(find("bc_wild_s2")->train_seed, 2);
  EXPECT_EQ(find("bc_wild_s2")->repeats, "bc_wild");
  EXPECT_EQ(find("bc_relabel_s2"), instances.end());  // a control: 2 seeds
  ASSERT_NE(find("bc_relabel_s1"), instances.end());
  // The controls differ from what they control in one setting each.
  const StudyArm world = arm("wam_flow3d_wild_world");
  EXPECT_EQ(world.human_action_weight, 0.0);
  EXPECT_EQ(world.head, "flow3d");
  EXPECT_TRUE(arm("bc_robot_cobatch").cotrain_batch);
  // Every comparison of the core arms names both of its arms among them.
  const auto comparisons = study_comparisons(core);
  EXPECT_GE(comparisons.size(), 8u);
  EXPECT_EQ(comparisons.front().a, "wam_flow3d_wild");
  EXPECT_EQ(comparisons.front().b, "bc_wild");
}

}  // namespace
}  // namespace egowam::pipeline
