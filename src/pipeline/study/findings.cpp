#include "egowam/pipeline/study_findings.h"

#include <algorithm>

#include "egowam/core/error.h"

namespace egowam::pipeline {

std::string verdict(const ComparisonRow& row, double paper_effect, double alpha) {
  const eval::Effect& e = row.success;
  const bool significant = row.adjusted_p < alpha;
  const int sign = row.comparison.claim_sign;
  // One seed says nothing about training seeds; no spread at all leaves nothing to test against.
  if (e.unit == "episodes") return sign == 0 ? "one seed: not tested" : "not testable (one seed)";
  if (!(e.se > 0)) return sign == 0 ? "no effect detected" : "not testable at this power";
  if (sign == 0) return significant ? "effect" : "no effect detected";
  if (significant) return (e.estimate > 0) == (sign > 0) ? "reproduced" : "contradicted";
  // Not significant: the interval either still holds the paper's effect (too wide to tell) or
  // lies entirely short of it.
  const double toward = sign > 0 ? e.ci.upper : -e.ci.lower;
  return toward < paper_effect ? "below the paper's effect" : "not testable at this power";
}

std::vector<ComparisonRow> compare_arms(const std::vector<ArmOutcomes>& arms,
                                        const std::vector<StudyComparison>& comparisons,
                                        const std::vector<std::string>& splits, const PrimaryComparison& primary) {
  std::map<std::string, const ArmOutcomes*> by_name;
  for (const auto& a : arms) by_name[a.arm.name] = &a;
  std::vector<StudyComparison> list = comparisons;
  auto is_primary = [&](const StudyComparison& c) { return c.a == primary.a && c.b == primary.b; };
  // The primary as the preset names it: a listed comparison in the other order is turned round
  // (its factor kept, its claim's sign flipped) rather than tested twice.
  auto it = std::find_if(list.begin(), list.end(), [&](const StudyComparison& c) {
    return is_primary(c) || (c.a == primary.b && c.b == primary.a);
  });
  if (it != list.end()) {
    if (!is_primary(*it)) {
      std::swap(it->a, it->b);
      it->claim_sign = -it->claim_sign;
      if (!it->claim.empty()) it->claim = "(reversed) " + it->claim;
    }
    std::rotate(list.begin(), it, it + 1);
  } else if (by_name.count(primary.a) && by_name.count(primary.b)) {
    list.insert(list.begin(), {primary.a, primary.b, "(the preset's primary comparison)", 0, ""});
  }
  std::vector<ComparisonRow> rows;
  for (const auto& c : list) {
    if (!by_name.count(c.a) || !by_name.count(c.b)) continue;
    const ArmOutcomes& a = *by_name.at(c.a);
    const ArmOutcomes& b = *by_name.at(c.b);
    for (const auto& split : splits) {
      if (!a.success.count(split) || !b.success.count(split)) continue;
      if (a.success.at(split).empty() || b.success.at(split).empty()) continue;
      ComparisonRow row;
      row.comparison = c;
      row.split = split;
      row.primary = is_primary(c) && split == primary.split;
      row.success = eval::paired_effect(a.success.at(split), b.success.at(split), primary.alpha);
      row.score = eval::paired_effect(a.score.at(split), b.score.at(split), primary.alpha);
      rows.push_back(row);
    }
  }
  // Holm across the secondary rows (on success); the primary is tested alone.
  std::vector<double> p;
  for (const auto& r : rows)
    if (!r.primary) p.push_back(r.success.p_value);
  const std::vector<double> adjusted = eval::holm_adjust(p);
  size_t next = 0;
  for (auto& r : rows) {
    r.adjusted_p = r.primary ? r.success.p_value : adjusted[next++];
    r.verdict = verdict(r, primary.paper_effect, primary.alpha);
  }
  std::stable_partition(rows.begin(), rows.end(), [](const ComparisonRow& r) { return r.primary; });
  return rows;
}

}  // namespace egowam::pipeline
