#include "egowam/pipeline/study_findings.h"

#include <algorithm>
#include <map>
#include <sstream>

namespace egowam::pipeline {

std::string compare_intervals(const nlohmann::json& a, const nlohmann::json& b) {
  double a_lo = a["score_ci95"][0], a_hi = a["score_ci95"][1], b_lo = b["score_ci95"][0], b_hi = b["score_ci95"][1];
  if (a_lo > b_hi) return "supports";
  if (a_hi < b_lo) return "contradicts";
  return "cannot separate";
}

std::vector<std::string> study_findings(const std::vector<ArmSummaries>& arms, const std::vector<std::string>& splits) {
  std::vector<std::ostringstream> out;
  auto add = [&]() -> std::ostringstream& {  // a new finding line
    out.emplace_back();
    return out.back();
  };
  // The paper's findings, judged on the 95 % score intervals of this run.
  std::map<std::string, const ArmSummaries*> by_name;
  for (const auto& r : arms) by_name[r.arm.name] = &r;
  auto has = [&](const char* n) { return by_name.count(n) > 0; };
  auto sj = [&](const char* n, const std::string& split) { return by_name.at(n)->split.at(split); };
  // "Strongest" / "weakest" among the arms present: contradicted when another arm's interval
  // lies on the wrong side, supported when it separates from every other, else not separable.
  auto extreme = [&](const char* name, const std::vector<std::string>& others, const std::string& split,
                     bool strongest) {
    std::string above, separated_from_all = "supports";
    int compared = 0;
    for (const auto& o : others) {
      if (!by_name.count(o) || o == name) continue;
      ++compared;
      const std::string c = strongest ? compare_intervals(sj(name, split), sj(o.c_str(), split))
                                      : compare_intervals(sj(o.c_str(), split), sj(name, split));
      if (c == "contradicts") above += (above.empty() ? "" : ", ") + by_name.at(o)->arm.label;
      if (c != "supports") separated_from_all = "cannot separate";
    }
    if (compared == 0) return std::string("not run");
    if (!above.empty()) return "contradicts (" + above + (strongest ? " above" : " below") + ")";
    return separated_from_all;
  };
  const std::vector<std::string> wild_arms = {"bc_wild", "wam_pixel_wild", "wam_pixelpt_wild", "wam_dino_wild",
                                              "wam_flow3d_wild"};
  for (const auto& split : splits) {
    if (has("bc_wild")) {
      for (const char* wam : {"wam_dino_wild", "wam_flow3d_wild"}) {
        if (!has(wam)) continue;
        add() << split << ": WAM co-training beats BC co-training with wild human data (" << by_name.at(wam)->arm.label
           << " vs BC + wild): " << compare_intervals(sj(wam, split), sj("bc_wild", split)) << ".";
      }
    }
    if (has("bc_unaligned") && has("bc_robot")) {
      add() << split << ": unaligned human data drags BC below robot-only: "
         << compare_intervals(sj("bc_robot", split), sj("bc_unaligned", split)) << "; WAM-3D-Flow + unaligned at or above robot-only: "
         << (has("wam_flow3d_unaligned")
                 ? (compare_intervals(sj("bc_robot", split), sj("wam_flow3d_unaligned", split)) == "supports" ? "contradicts"
                                                                                                     : "does not contradict")
                 : "not run")
         << ".";
    }
  }
  auto has_split = [&](const std::string& s) { return std::find(splits.begin(), splits.end(), s) != splits.end(); };
  if (has("wam_dino_wild") && has_split("wild"))
    add() << "DINO strongest on the human-covered wild split (among the wild co-trained arms): "
       << extreme("wam_dino_wild", wild_arms, "wild", true) << ".";
  if (has("wam_dino_wild") && has_split("ood")) add() << "DINO strongest OOD (among the wild co-trained arms): " << extreme("wam_dino_wild", wild_arms, "ood", true) << ".";
  if (has("wam_flow3d_wild")) add() << "3D flow strongest ID (among the wild co-trained arms): " << extreme("wam_flow3d_wild", wild_arms, "id", true) << ".";
  // Named, not a temporary in the call: GCC 16 warned (-Wfree-nonheap-object) on the temporary.
  const std::vector<std::string> feature_wam_arms = {"wam_dino_wild", "wam_flow3d_wild"};
  if (has("wam_pixel_wild")) {
    add() << "Pixel transfers weakest (id, among the WAM arms): "
       << extreme("wam_pixel_wild", feature_wam_arms, "id", false) << ".";
  }
  // The machinery control: co-training with zero embodiment gap must not hurt.
  if (has("bc_relabel") && has("bc_robot")) {
    for (const auto& split : splits) {
      const std::string c = compare_intervals(sj("bc_robot", split), sj("bc_relabel", split));
      add() << split << " (control, not a paper finding): co-training with relabelled robot data (zero embodiment "
         << "gap) is not below robot-only BC: "
         << (c == "supports" ? "FAILS (relabel below robot-only on non-overlapping intervals: the co-training machinery "
                               "itself is wrong)"
                             : "holds (" + c + ")")
         << ".";
    }
  }
  // Not one of the paper's findings, but the baseline every co-training claim rests on.
  if (has("bc_robot")) {
    for (const auto& split : splits) {
      std::vector<std::string> below, above;
      for (const auto& o : wild_arms) {
        if (!has(o.c_str())) continue;
        const std::string c = compare_intervals(sj(o.c_str(), split), sj("bc_robot", split));
        if (c == "contradicts") below.push_back(by_name.at(o)->arm.label);
        if (c == "supports") above.push_back(by_name.at(o)->arm.label);
      }
      auto list = [](const std::vector<std::string>& v) {
        std::string joined;
        for (const auto& x : v) joined += (joined.empty() ? "" : ", ") + x;
        return joined.empty() ? std::string("none") : joined;
      };
      add() << split << " (not a paper finding): wild co-trained arms above robot-only BC: " << list(above)
         << "; below it: " << list(below) << ".";
    }
  }
  std::vector<std::string> lines;
  for (const auto& o : out) lines.push_back(o.str());
  return lines;
}

}  // namespace egowam::pipeline
