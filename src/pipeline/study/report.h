#pragma once
// The study's report: report.md with its figures from the arms' summaries, analyses, training
// metrics and the stage timings. Private to src/pipeline/study/.
#include <string>
#include <vector>

#include "pipeline/study/stages.h"

namespace egowam::pipeline::study {

/// Writes <study>/report.md and figures/; returns the report's path.
std::string write_report(const Plan& p, const std::vector<ArmResult>& results, double seconds);

}  // namespace egowam::pipeline::study
