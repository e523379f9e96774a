#pragma once
// The study's findings with the training seed as the unit (issue 43): every comparison of two
// arms that differ in one factor is an effect (arm a minus arm b, in success and in score) with
// a 95 % interval over training seeds of the per-seed paired differences (eval/effects.h), a
// p-value, and Holm's adjustment across the secondary comparisons. One primary comparison,
// named in the preset before the run (study.primary), is tested alone at 5 %. A comparison that
// tests a claim of the paper gets a verdict. Works on any outcomes (simulated ones in tests),
// not only on a study folder. Torch-free.
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

#include "egowam/eval/effects.h"
#include "egowam/pipeline/study.h"

namespace egowam::pipeline {

/// One arm's evaluation summaries by split (eval summary.json objects).
struct ArmSummaries {
  StudyArm arm;
  std::map<std::string, nlohmann::json> split;
};

/// One arm's outcomes on each split, its training seeds (0 .. n-1) as rows, the split's episode
/// seeds (the same list for every arm and seed) as columns.
struct ArmOutcomes {
  StudyArm arm;  ///< the arm (seed 0's name)
  std::map<std::string, eval::SeedOutcomes> success, score;
};

/// The comparison the preset names as primary.
struct PrimaryComparison {
  std::string a, b, split;
  double paper_effect = 0.08;  ///< the paper's smallest effect, absolute success (study.paper_effect)
  double alpha = 0.05;
};

struct ComparisonRow {
  StudyComparison comparison;
  std::string split;
  eval::Effect success, score;
  bool primary = false;
  /// The p-value the verdict uses: the primary's own; Holm-adjusted across every secondary row.
  double adjusted_p = 1;
  /// Claim rows: "reproduced" / "contradicted" (significant, after adjustment, in the claimed /
  /// the other direction), "below the paper's effect" (not significant, and the unadjusted 95 %
  /// interval lies short of the paper's effect), "not testable at this power" (not significant,
  /// the interval holds the paper's effect, or the differences have no spread) or "not
  /// testable (one seed)"; other rows: "effect", "no effect detected" or "one seed: not tested".
  std::string verdict;
};

/// Every comparison on every split where both arms have outcomes (the primary first: turned
/// round when `comparisons` lists it in the other order, added when it lacks it), with the
/// adjusted p-values (Holm over every row but the primary) and verdicts.
std::vector<ComparisonRow> compare_arms(const std::vector<ArmOutcomes>& arms,
                                        const std::vector<StudyComparison>& comparisons,
                                        const std::vector<std::string>& splits, const PrimaryComparison& primary);

/// The verdict of one row (see ComparisonRow::verdict).
std::string verdict(const ComparisonRow& row, double paper_effect, double alpha);

}  // namespace egowam::pipeline
