#include "pipeline/study/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "egowam/core/log.h"
#include "egowam/core/plot.h"
#include "egowam/core/runtime.h"
#include "egowam/eval/bounds.h"
#include "egowam/sim/tasks/task.h"
#include "egowam/train/metrics_log.h"
#include "egowam/train/run_dir.h"
#include "egowam/train/trainer.h"

namespace egowam::pipeline::study {
namespace {

std::string fmt(double v, int precision = 2) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << v;
  return out.str();
}

// Three significant digits in any magnitude: a 3D-flow MSE in m^2 (~1e-5) must not print as 0.0000.
std::string fmt_sig(double v) {
  std::ostringstream out;
  out << std::setprecision(3) << v;
  return out.str();
}

// Arms trained with a second seed: each seed's successes, and both pooled with a Clopper-Pearson
// interval and the spread between seeds.
void write_seed_section(std::ostringstream& md, const std::vector<ArmResult>& results,
                        const std::vector<std::string>& splits) {
  std::map<std::string, std::vector<const ArmResult*>> groups;  // first-seed arm -> its seeds
  for (const auto& r : results) groups[r.arm.repeats.empty() ? r.arm.name : r.arm.repeats].push_back(&r);
  bool header = false;
  for (const auto& [base, members] : groups) {
    if (members.size() < 2) continue;
    if (!header) {
      md << "\n## Training seeds\n\nArms trained with more than one seed (same data, same evaluation seeds): "
         << "the successes of each, pooled with a two-sided 95 % Clopper-Pearson interval, and the spread (largest "
         << "minus smallest success rate).\n\n| arm | split | per seed | pooled | CP 95% | spread |\n|---|---|---|---|---|---|\n";
      header = true;
    }
    for (const auto& split : splits) {
      int64_t k = 0, n = 0;
      double lo = 1, hi = 0;
      std::string per;
      for (const ArmResult* m : members) {
        const auto& s = m->split.at(split);
        const int sk = s["successes"].get<int>(), sn = s["episodes"].get<int>();
        k += sk;
        n += sn;
        lo = std::min(lo, s["success_rate"].get<double>());
        hi = std::max(hi, s["success_rate"].get<double>());
        per += (per.empty() ? "" : ", ") + std::to_string(sk) + "/" + std::to_string(sn);
      }
      const eval::Interval cp = eval::clopper_pearson_interval(k, n);
      md << "| " << members.front()->arm.label << " | " << split << " | " << per << " | " << k << "/" << n << " = "
         << fmt(n > 0 ? static_cast<double>(k) / n : 0.0) << " | [" << fmt(cp.lower) << ", " << fmt(cp.upper) << "] | "
         << fmt(hi - lo) << " |\n";
    }
  }
}

// Transfer diagnostics of every co-trained arm from its metrics.csv (train/trainer.h): the
// other embodiment's gradient norm over the robot's per shared module group and the cosine
// between their gradients, averaged over the diagnostic steps of the second half of training.
void write_transfer_section(std::ostringstream& md, const Plan& p, const std::vector<ArmResult>& results,
                            const std::string& figures) {
  std::vector<LineSeries> cos_curves, ratio_curves;
  std::ostringstream table;
  for (const auto& r : results) {
    if (r.arm.human.empty()) continue;
    const std::string other = r.arm.human == "relabel" ? "relabel" : "human";
    const auto metrics = train::read_metrics_csv(fs::join(p.run(r.arm.name), "metrics.csv"));
    if (!metrics.count("grad_cos/shared")) continue;
    const auto& steps = metrics.at("step");
    const double last = steps.empty() ? 0 : steps.back();
    std::vector<double> x, cos_shared, ratio_shared;
    for (size_t i = 0; i < steps.size(); ++i) {
      const double c = metrics.at("grad_cos/shared")[i];
      if (!std::isfinite(c)) continue;
      double ro = 0, oo = 0;
      for (const auto& g : train::kSharedGradGroups) {
        auto a = metrics.find("grad/robot/" + g), b = metrics.find("grad/" + other + "/" + g);
        if (a == metrics.end() || b == metrics.end() || !std::isfinite(a->second[i]) || !std::isfinite(b->second[i])) continue;
        ro += a->second[i] * a->second[i];
        oo += b->second[i] * b->second[i];
      }
      x.push_back(steps[i]);
      cos_shared.push_back(c);
      ratio_shared.push_back(ro > 0 ? std::sqrt(oo / ro) : NAN);
    }
    if (x.empty()) continue;
    cos_curves.push_back({r.arm.name, x, cos_shared});
    ratio_curves.push_back({r.arm.name, x, ratio_shared});
    for (const auto& g : train::kSharedGradGroups) {
      auto a = metrics.find("grad/robot/" + g), b = metrics.find("grad/" + other + "/" + g);
      auto c = metrics.find("grad_cos/" + g);
      if (a == metrics.end() || b == metrics.end() || c == metrics.end()) continue;
      double ratio = 0, cosine = 0;
      int n = 0;
      for (size_t i = 0; i < steps.size(); ++i) {
        if (steps[i] < last / 2 || !std::isfinite(c->second[i]) || !(a->second[i] > 0)) continue;
        ratio += b->second[i] / a->second[i];
        cosine += c->second[i];
        ++n;
      }
      if (n == 0) continue;
      table << "| " << r.arm.label << " | " << g << " | " << fmt(ratio / n, 3) << " | " << fmt(cosine / n, 3) << " | "
            << n << " |\n";
    }
  }
  if (cos_curves.empty()) return;
  md << "\n## Transfer diagnostics\n\nPer co-trained arm and shared module group: the norm of the other embodiment's "
     << "share of the loss gradient over the robot's (1 = equal pull), and the cosine between the two gradients "
     << "(0 = orthogonal, < 0 = they fight), averaged over the diagnostic steps (every train.diagnostics_every) of "
     << "the second half of training. Per-module norms per embodiment are in each run's metrics.csv "
     << "(grad/<embodiment>/<group>).\n\n| arm | group | norm other / robot | cosine | steps |\n|---|---|---|---|---|\n"
     << table.str();
  plot_lines(fs::join(figures, "grad_cos.png"), {"gradient cosine, other embodiment vs robot (shared modules)", "step",
                                                 "cosine", false}, cos_curves);
  plot_lines(fs::join(figures, "grad_ratio.png"), {"gradient norm, other embodiment / robot (shared modules)", "step",
                                                   "ratio", true}, ratio_curves);
  md << "\n![gradient cosine](figures/grad_cos.png)\n\n![gradient ratio](figures/grad_ratio.png)\n";
}

// Held-out validation losses (train.val, heldout_* datasets) of every arm that logged them:
// the robot's action loss on lab frames no arm trained on is evidence about transfer that
// needs no rollout and touches no evaluation seed.
void write_validation_section(std::ostringstream& md, const Plan& p, const std::vector<ArmResult>& results,
                              const std::string& figures) {
  std::ostringstream table;
  std::vector<LineSeries> curves;
  auto last_finite = [](const std::vector<double>& v) {
    for (size_t i = v.size(); i-- > 0;)
      if (std::isfinite(v[i])) return v[i];
    return std::numeric_limits<double>::quiet_NaN();
  };
  for (const auto& r : results) {
    const auto metrics = train::read_metrics_csv(fs::join(p.run(r.arm.name), "metrics.csv"));
    auto robot = metrics.find("val/action/robot");
    if (robot == metrics.end()) continue;
    auto column = [&](const std::string& name) {
      auto it = metrics.find(name);
      return it == metrics.end() ? std::string("-") : fmt(last_finite(it->second), 4);
    };
    table << "| " << r.arm.label << " | " << column("val/action/robot") << " | " << column("val/action/human") << " | "
          << column("val/world/robot") << " | " << column("val/world/human") << " | " << column("val/pos_mm/robot")
          << " | " << column("val/pos_mm_holding/robot") << " | " << column("val/rot_deg/robot") << " | " << column("val/grip/robot") << " |\n";
    std::vector<double> x, y;
    for (size_t i = 0; i < robot->second.size(); ++i)
      if (std::isfinite(robot->second[i])) {
        x.push_back(metrics.at("step")[i]);
        y.push_back(robot->second[i]);
      }
    curves.push_back({r.arm.name, x, y});
  }
  if (curves.empty()) return;
  md << "\n## Held-out losses\n\nAt the last step, on frames of study.heldout_episodes episodes per embodiment no arm "
     << "trained on (heldout_robot; heldout_human_wild, default style, also for the unaligned arms), with fixed "
     << "flow-matching draws, no augmentation, dropout off (train.val). Lower robot action loss than robot-only BC "
     << "means the second embodiment's data helped the robot's action head fit unseen robot frames. The last four "
     << "columns are the robot's sampled chunks (model.action_head.steps Euler steps) against the demonstrated ones: "
     << "mean end-effector position error (mm; also over the chunks that start holding the cup: transport and "
     << "placing), rotation error (degrees) and gripper closure error, over every step of the chunk (- where the "
     << "run predates them).\n\n"
     << "| arm | action, robot | action, human | world, robot | world, human | pos mm, robot | holding pos mm | "
     << "rot deg, robot | grip, robot |\n|---|---|---|---|---|---|---|---|---|\n"
     << table.str();
  plot_lines(fs::join(figures, "val_action_robot.png"), {"held-out robot action loss", "step", "action loss", true},
             curves);
  md << "\n![held-out robot action loss](figures/val_action_robot.png)\n";
}

// The steps each arm's run actually holds (its latest checkpoint): "3000 steps per arm", or
// the arms that differ from the plan named with theirs.
// How far the episodes got: the sub-task stage each evaluation episode reached
// (eval/<arm>_<split>/episodes.csv), so that a gap between arms can be placed in the grasp or
// in what comes after it.
void write_stage_section(std::ostringstream& md, const Plan& p, const std::vector<ArmResult>& results) {
  const std::vector<std::string> names = sim::make_task(p.task)->stage_names();
  const int S = static_cast<int>(names.size());
  std::ostringstream table;
  auto row = [&](const std::string& label, const std::string& split, const std::vector<int64_t>& counts) {
    int64_t n = 0, started = 0;
    for (int s = 0; s <= S; ++s) n += counts[s], started += s > 0 ? counts[s] : 0;
    table << "| " << label << " | " << split;
    for (int s = 0; s <= S; ++s) table << " | " << counts[s];
    table << " | " << (n ? fmt(double(started) / n) : "-") << " | "
          << (started ? fmt(double(counts[S]) / started) + " (" + std::to_string(counts[S]) + "/" + std::to_string(started) + ")" : "-")
          << " |\n";
  };
  for (const auto& r : results) {
    std::vector<int64_t> all(S + 1, 0);
    bool any = false;
    for (const auto& split : p.splits) {
      const std::string csv = fs::join(p.eval(r.arm.name, split), "episodes.csv");
      if (!fs::exists(csv)) continue;
      std::vector<int64_t> counts(S + 1, 0);
      for (double stage : train::read_metrics_csv(csv).at("stage"))
        ++counts[std::clamp(static_cast<int>(stage), 0, S)];
      for (int s = 0; s <= S; ++s) all[s] += counts[s];
      if (split == "id") row(r.arm.label, split, counts);
      any = true;
    }
    if (any) row(r.arm.label, "all splits", all);
  }
  md << "\n## How far the episodes got\n\nEpisodes by the last sub-task stage they completed (0: none), on the id "
     << "split and over every split; then the fraction that completed the first stage (" << names.front()
     << ") and, of those, the fraction that completed the task. A co-trained arm below robot-only BC in the first "
     << "column loses in the grasp; in the last, after it.\n\n| arm | split | none";
  for (const auto& n : names) md << " | " << n;
  md << " | " << names.front() << " rate | " << names.back() << " given " << names.front() << " |\n|---|---|";
  for (int s = 0; s <= S + 2; ++s) md << "---|";
  md << "\n" << table.str();
}

std::string trained_steps(const Plan& p, const std::vector<ArmResult>& results) {
  std::string odd;
  for (const auto& r : results) {
    const int64_t steps = train::latest_step(p.run(r.arm.name));
    if (steps != p.train_steps) odd += (odd.empty() ? "" : ", ") + r.arm.name + " " + std::to_string(steps);
  }
  return std::to_string(p.train_steps) + " steps per arm" + (odd.empty() ? "" : " (except: " + odd + ")");
}

}  // namespace

std::string write_report(const Plan& p, const std::vector<ArmResult>& results, double seconds) {
  std::ostringstream md;
  md << "# Study: " << p.task << " (configs/" << std::filesystem::path(p.config.file()).filename().string() << ")\n\n"
     << "Robot lab demos: " << p.robot_episodes << "; human in-the-wild: " << p.wild_episodes
     << "; human unaligned: " << p.unaligned_episodes << "; in-domain human: " << p.indomain_episodes
     << ". Object placement ranges: " << fmt(p.placement) << " of the task's (study.placement), for every dataset and split"
     << ". Evaluation: " << p.eval_episodes << " fixed seeds per split (sim::split_seeds: id from 1000000, ood from "
     << "2000000, wild from 3000000; never used for calibration). Splits: id (the robot data's lab scenes), wild (the "
     << "in-the-wild scenes and cups of the wild human data, never in the robot's), ood (fully novel: unseen cups, or "
     << "novel tables and heights, outside the human data too). Success with one-sided 95 % lower bounds "
     << "(randomised UMA; Clopper-Pearson) and mean normalised sub-task score with a 95 % t-interval. "
     << "Training: " << trained_steps(p, results) << ", seed "
     << p.seed << " for every arm (', seed 2' arms: " << p.seed + 1 << "); loss weighting "
     << p.loss_weighting << ", batch " << p.robot_batch
     << " robot + " << p.human_batch << " of the other embodiment. "
     << "Wall time of this invocation: " << format_duration(seconds) << ".\n\n"
     << "| arm | split | success | UMA 95% lower | CP 95% | score | score 95% |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    for (const auto& split : p.splits) {
      const auto& s = r.split.at(split);
      md << "| " << r.arm.label << " | " << split << " | " << s["successes"].get<int>() << "/" << s["episodes"].get<int>()
         << " = " << fmt(s["success_rate"]) << " | " << fmt(s["success_lower_uma95"]) << " | [" << fmt(s["success_cp95"][0])
         << ", " << fmt(s["success_cp95"][1]) << "] | " << fmt(s["score_mean"]) << " | [" << fmt(s["score_ci95"][0]) << ", "
         << fmt(s["score_ci95"][1]) << "] |\n";
    }
  }
  // Figures: score and success per arm and split, with their 95 % intervals.
  std::string figures = fs::join(p.dir, "figures");
  fs::ensure_dir(figures);
  for (const char* what : {"score", "success"}) {
    std::vector<BarSeries> series;
    for (const auto& r : results) {
      BarSeries s{r.arm.label, {}, {}, {}};
      for (const auto& split : p.splits) {
        const auto& j = r.split.at(split);
        if (std::string(what) == "score") {
          s.value.push_back(j["score_mean"]);
          s.lower.push_back(j["score_ci95"][0]);
          s.upper.push_back(j["score_ci95"][1]);
        } else {
          s.value.push_back(j["success_rate"]);
          s.lower.push_back(j["success_cp95"][0]);
          s.upper.push_back(j["success_cp95"][1]);
        }
      }
      series.push_back(s);
    }
    BarPlot plot{std::string(what == std::string("score") ? "normalised score" : "success rate") + " (95% interval)",
                 what, p.splits, 0, 1.05, 1100, 500};
    plot_bars(fs::join(figures, std::string(what) + ".png"), plot, series);
    md << "\n![" << what << "](figures/" << what << ".png)\n";
  }
  // Training curves of every arm.
  std::vector<LineSeries> curves;
  for (const auto& r : results) {
    auto table = train::read_metrics_csv(fs::join(p.run(r.arm.name), "metrics.csv"));
    curves.push_back({r.arm.name + " action", table.at("step"), table.at("action")});
  }
  plot_lines(fs::join(figures, "action_loss.png"), {"action loss per arm", "step", "action loss", true}, curves);
  md << "\n![action loss](figures/action_loss.png)\n";
  write_seed_section(md, results, p.splits);
  write_transfer_section(md, p, results, figures);
  write_stage_section(md, p, results);
  write_validation_section(md, p, results, figures);

  // Compute: every stage's time, summed over the invocations that did work.
  const std::string timings = fs::join(p.dir, "timings.json");
  if (fs::exists(timings)) {
    std::vector<std::pair<std::string, double>> stages;  // first-run order
    for (const auto& s : nlohmann::json::parse(fs::read_text(timings)).value("stages", nlohmann::json::array())) {
      const std::string name = s.at("stage");
      auto it = std::find_if(stages.begin(), stages.end(), [&](const auto& e) { return e.first == name; });
      if (it == stages.end()) stages.emplace_back(name, s.at("seconds").get<double>());
      else it->second += s.at("seconds").get<double>();
    }
    std::map<std::string, double> by_kind;  // "collect", "pretrain", "prepare", "train", "eval", "analyse"
    double total = 0;
    for (const auto& [name, sec] : stages) {
      by_kind[name.substr(0, name.find(' '))] += sec;
      total += sec;
    }
    md << "\n## Compute\n\nStage times from `timings.json`, summed over the invocations that ran them (stages a "
       << "rerun skipped add nothing); this invocation: " << runtime_threads() << " intra-op threads, "
       << resolve_workers(0) << " cores. Total: "
       << format_duration(total) << " (";
    bool first = true;
    for (const auto& [kind, sec] : by_kind) {
      md << (first ? "" : ", ") << kind << " " << format_duration(sec);
      first = false;
    }
    md << ").\n";
    const std::string schedule = fs::join(p.dir, "schedule.json");
    if (fs::exists(schedule)) {
      const auto j = nlohmann::json::parse(fs::read_text(schedule), nullptr, false);
      if (j.is_object() && j.contains("stages") && !j["stages"].empty()) {
        double wall = 0;
        for (const auto& s : j["stages"]) wall = std::max(wall, s.value("end_s", 0.0));
        md << "\nThe last invocation ran " << j["stages"].size() << " stages after data collection side by side, "
           << j.value("slots", 0) << " at a time with " << j.value("threads_per_stage", 0)
           << " thread(s) each, in " << format_duration(wall) << " of wall time (`schedule.json`); their times "
           << "overlap, so they sum to more than the wall time.\n\n![schedule](figures/schedule.png)\n";
      }
    }
    md << "\n| stage | time |\n|---|---|\n";
    for (const auto& [name, sec] : stages) md << "| " << name << " | " << format_duration(sec) << " |\n";
  }

  // Inside the models: embodiment mixing of trunk embeddings, world-head samples.
  md << "\n## Trunk embeddings\n\nMean of the trunk's action-token outputs for "
     << p.embed_points << " training samples per embodiment (spread evenly over "
     << "the frames, no augmentation), projected by PCA. k-NN mixing: the fraction of each point's k nearest "
     << "neighbours (full space) from the other embodiment, divided by its value under random labels "
     << "(1 = fully mixed, 0 = separated). The trunk is given an embodiment embedding, so raw mixing is near 0 by "
     << "construction; centred mixing is the same measure after subtracting each embodiment's mean embedding, and "
     << "the phase gap compares the task progress (frame / episode length) of each sample and its nearest "
     << "other-embodiment neighbour (centred) with the gap between random cross-embodiment pairs (0 = same "
     << "point of the task, 1 = chance).\n\n| arm | k | other-embodiment neighbours | mixing | centred mixing | "
     << "phase gap |\n|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.analysis.contains("embedding")) continue;
    const auto& e = r.analysis["embedding"];
    auto value = [&](const char* key) { return e.contains(key) ? fmt(e[key], 3) : std::string("-"); };
    md << "| " << r.arm.label << " | " << e["k"].get<int>() << " | " << fmt(e["other_fraction"], 3) << " | "
       << fmt(e["mixing"], 3) << " | " << value("centred_mixing") << " | " << value("phase_gap") << " |\n";
  }
  for (const auto& r : results)
    if (r.analysis.contains("embedding"))
      md << "\n![" << r.arm.name << " embeddings](" << r.analysis["embedding"]["figure"].get<std::string>() << ")\n";
  md << "\n## World-head samples\n\nHeld-out variance explained: 1 - MSE / variance of the target, with the "
     << "mean of 4 samples as the prediction, over frames of study.heldout_episodes episodes no arm trained on "
     << "(" << p.heldout_episodes << " per embodiment; robot: lab; human: wild default style, also for the unaligned arms; flow3d: known points only); 0 = no "
     << "better than predicting the mean target. Training samples of each embodiment, the head's sample (" 
     << p.world_sampler_steps << " integration steps) next to its target; "
     << "MSE in the target's units.\n\n";
  for (const auto& r : results) {
    if (!r.analysis.contains("world")) continue;
    md << "- " << r.arm.label << ": MSE " << fmt_sig(r.analysis["world"]["mse"].get<double>());
    if (r.analysis["world"].contains("heldout")) {
      md << "; held-out variance explained";
      for (const auto& [e, f] : r.analysis["world"]["heldout"].items())
        md << " " << e << " " << fmt(f["explained"].get<double>(), 3) << " (" << f["samples"].get<int>() << " frames)";
    }
    md << "\n\n  !["
       << r.arm.name << " world samples](" << r.analysis["world"]["figure"].get<std::string>() << ")\n";
  }

  md << "\n## Findings (judged on non-overlapping 95 % score intervals)\n\n";
  std::vector<ArmSummaries> summaries;
  for (const auto& r : results) summaries.push_back(r);
  for (const auto& line : study_findings(summaries, p.splits)) md << "- " << line << "\n";
  md << "\nNumbers are as measured in this run; 'cannot separate' means the 95 % intervals overlap.\n";
  std::string path = fs::join(p.dir, "report.md");
  fs::write_text_atomic(path, md.str());
  return path;
}

}  // namespace egowam::pipeline::study
