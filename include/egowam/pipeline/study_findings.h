#pragma once
// The paper's findings judged on a study's evaluation summaries: a claim "A beats B" holds
// when A's 95 % score interval lies above B's, is contradicted when it lies below, and cannot
// be separated when they overlap. Works on any summaries (hand-made ones in tests), not only
// on a study folder. Torch-free.
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

#include "egowam/pipeline/study.h"

namespace egowam::pipeline {

/// One arm's evaluation summaries by split (eval summary.json objects; the findings read
/// `score_ci95`).
struct ArmSummaries {
  StudyArm arm;
  std::map<std::string, nlohmann::json> split;
};

/// "supports" when a's score interval lies above b's, "contradicts" when below, else
/// "cannot separate".
std::string compare_intervals(const nlohmann::json& a, const nlohmann::json& b);

/// One line per finding (no list marker), for the arms present: WAM vs BC with wild human
/// data, unaligned data vs robot-only, which head is strongest where, the relabel control,
/// and which wild co-trained arms sit above or below robot-only BC.
std::vector<std::string> study_findings(const std::vector<ArmSummaries>& arms, const std::vector<std::string>& splits);

}  // namespace egowam::pipeline
