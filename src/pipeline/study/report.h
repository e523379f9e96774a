#pragma once
// The study's report: report.md with its figures from the arms' summaries, analyses, training
// metrics and the stage timings. Private to src/pipeline/study/.
#include <string>
#include <vector>

#include "pipeline/study/stages.h"

namespace egowam::pipeline::study {

/// Writes <study>/report.md and figures/ for the arms `bases` (seed 0 of each) from the results
/// of every arm x seed; returns the report's path.
std::string write_report(const Plan& p, const std::vector<StudyArm>& bases, const std::vector<ArmResult>& results,
                         double seconds);

/// The pilot's report: <study>/pilot.md and pilot.json, the variance components of the primary
/// comparison's arms on the calibration split and the seeds x episodes that effects need.
std::string write_pilot_report(const Plan& p, const std::vector<StudyArm>& bases,
                               const std::vector<ArmResult>& results, double seconds);

/// Each base arm's outcomes (success and score, training seeds as rows) read from the
/// episodes.csv of its seeds' evaluations (blind: the blind ones); arms or splits without any
/// are left empty.
std::vector<ArmOutcomes> read_outcomes(const Plan& p, const std::vector<StudyArm>& bases,
                                       const std::vector<ArmResult>& results, bool blind);

}  // namespace egowam::pipeline::study
