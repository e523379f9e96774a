#include "pipeline/study/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/plot.h"
#include "egowam/core/runtime.h"
#include "egowam/eval/bounds.h"
#include "egowam/eval/effects.h"
#include "egowam/sim/tasks/task.h"
#include "egowam/train/metrics_log.h"
#include "egowam/run/run_dir.h"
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

std::string base_name(const StudyArm& arm) { return arm.repeats.empty() ? arm.name : arm.repeats; }

std::string signed_fmt(double v, int precision = 2) { return (v >= 0 ? "+" : "") + fmt(v, precision); }

std::string effect_text(const eval::Effect& e) {
  return signed_fmt(e.estimate) + " [" + signed_fmt(e.ci.lower) + ", " + signed_fmt(e.ci.upper) + "]";
}

std::string p_text(double p) {
  if (p < 0.001) return "<0.001";
  return fmt(p, 3);
}

// Each training seed's mean outcome.
std::vector<double> seed_rates(const eval::SeedOutcomes& y) {
  std::vector<double> rates;
  for (const auto& row : y) rates.push_back(row.empty() ? 0.0 : std::accumulate(row.begin(), row.end(), 0.0) / row.size());
  return rates;
}

// Mean of per-seed rates with a 95 % t-interval over seeds (one seed: its episodes' interval).
eval::MeanInterval seed_mean(const eval::SeedOutcomes& y) {
  const std::vector<double> rates = seed_rates(y);
  return eval::mean_interval(rates.size() > 1 ? rates : (y.empty() ? rates : y.front()));
}

// Per arm and split: each training seed's successes, their mean with a 95 % interval over
// seeds, and the variance components (eval/effects.h).
void write_seed_table(std::ostringstream& md, const std::vector<ArmOutcomes>& outcomes,
                      const std::vector<std::string>& splits) {
  md << "\n## Arms, seed by seed\n\nEvery arm x training seed on the same episode seeds. Mean success over seeds "
     << "with a 95 % t-interval over seeds (one seed: over its episodes); sd of the seed rates; the seed component "
     << "sigma_seed (episode noise removed) with its one-sided 80 % upper bound; mean sub-task score.\n\n"
     << "| arm | split | seeds x episodes | successes per seed | mean success | 95 % over seeds | sd of seed rates | "
     << "sigma_seed (80 % upper) | mean score |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& a : outcomes) {
    for (const auto& split : splits) {
      if (!a.success.count(split) || a.success.at(split).empty()) continue;
      const auto& y = a.success.at(split);
      const std::vector<double> rates = seed_rates(y);
      std::string per;
      for (size_t s = 0; s < y.size(); ++s)
        per += (per.empty() ? "" : ", ") + std::to_string(std::lround(rates[s] * y[s].size())) + "/" +
               std::to_string(y[s].size());
      const auto mean = seed_mean(y);
      const auto comp = eval::variance_components(y);
      double sd = 0;
      for (double r : rates) sd += (r - mean.mean) * (r - mean.mean);
      sd = rates.size() > 1 ? std::sqrt(sd / (rates.size() - 1)) : 0;
      md << "| " << a.arm.label << " | " << split << " | " << comp.seeds << " x " << comp.episodes << " | " << per
         << " | " << fmt(mean.mean) << " | [" << fmt(mean.interval.lower) << ", " << fmt(mean.interval.upper) << "] | "
         << (rates.size() > 1 ? fmt(sd, 3) : "-") << " | "
         << (comp.seeds > 1 ? fmt(comp.sigma_seed, 3) + " (" + fmt(comp.sigma_seed_upper, 3) + ")" : "-") << " | "
         << fmt(seed_mean(a.score.at(split)).mean) << " |\n";
    }
  }
}

const ArmOutcomes* find_outcomes(const std::vector<ArmOutcomes>& outcomes, const std::string& name) {
  for (const auto& a : outcomes)
    if (a.arm.name == name) return &a;
  return nullptr;
}

// The primary comparison, every secondary one with Holm-adjusted p, the paper's claims, and
// the minimum detectable effect of the primary from this run's variances.
void write_effects_section(std::ostringstream& md, const Plan& p, const std::vector<StudyArm>& bases,
                           const std::vector<ArmOutcomes>& outcomes, const std::string& figures) {
  const PrimaryComparison primary{p.primary_a, p.primary_b, p.primary_split, p.paper_effect, 0.05};
  const auto rows = compare_arms(outcomes, study_comparisons(bases), p.splits, primary);
  auto label = [&](const std::string& name) {
    const ArmOutcomes* a = find_outcomes(outcomes, name);
    return a ? a->arm.label : name;
  };
  md << "\n## Effects\n\nEach comparison is arm a minus arm b, which differ in the one factor named. Effect = mean "
     << "over training seeds of the per-seed paired difference (seed k of both arms on the same block of episode "
     << "seeds, its own), with a 95 % t-interval over seeds (it holds both seed and episode variance) and a "
     << "two-sided p-value (rows marked 'episodes' had one seed: their interval holds episode noise only, and they "
     << "test nothing about training seeds). The primary comparison (study.primary, named before the run: "
     << label(p.primary_a) << " vs " << label(p.primary_b) << ", " << p.primary_split << ") is tested alone at 5 %; "
     << "the other " << (rows.empty() ? 0 : rows.size() - (rows.front().primary ? 1 : 0))
     << " rows' p-values are Holm-adjusted together (family-wise 5 %), so a secondary row needs a much smaller "
     << "raw p.\n\n";
  const ComparisonRow* prim = nullptr;
  for (const auto& r : rows)
    if (r.primary) prim = &r;
  if (prim) {
    const auto* a = find_outcomes(outcomes, p.primary_a);
    const auto* b = find_outcomes(outcomes, p.primary_b);
    const auto pc = eval::pair_components(a->success.at(p.primary_split), b->success.at(p.primary_split));
    const int S = prim->success.seeds, E = prim->success.episodes;
    const double mde = eval::minimum_detectable_effect(pc.sigma_d_seed_upper, pc.sigma_d_episode, S, E);
    const double mde_point = eval::minimum_detectable_effect(pc.sigma_d_seed, pc.sigma_d_episode, S, E);
    const int need = S > 1 ? eval::seeds_needed(pc.sigma_d_seed_upper, pc.sigma_d_episode, E, p.paper_effect) : 0;
    md << "**Primary:** " << label(p.primary_a) << " minus " << label(p.primary_b) << " on " << p.primary_split
       << ", success " << effect_text(prim->success) << " (p " << p_text(prim->success.p_value) << ", " << S
       << " seeds x " << E << " episodes), score " << effect_text(prim->score) << ": **" << prim->verdict << "**.\n\n"
       << "Minimum detectable effect of this run (80 % power, 5 % two-sided, paired t over " << S << " seeds): **"
       << (std::isfinite(mde) ? fmt(mde, 3) : std::string("none (one seed)")) << "** in absolute success, from the "
       << "80 % upper bound of the seed component of the paired difference (sigma_d,seed " << fmt(pc.sigma_d_seed, 3)
       << ", upper " << fmt(pc.sigma_d_seed_upper, 3) << "; per-episode sigma_d " << fmt(pc.sigma_d_episode, 3)
       << ", within-seed correlation of the two arms' episodes " << fmt(pc.episode_correlation, 2) << "); "
       << (std::isfinite(mde_point) ? fmt(mde_point, 3) : std::string("-")) << " at the point estimate. The paper's "
       << "effect (" << fmt(p.paper_effect) << ") would need "
       << (S < 2 ? std::string("- (one seed has no seed variance to size from)")
                 : need > 0 ? std::to_string(need) : std::string("more than 1000"))
       << " seeds at " << E << " episodes each.\n\n";
  } else {
    md << "**No primary comparison:** its arms (" << p.primary_a << ", " << p.primary_b << ", study.primary) are not "
       << "both among this invocation's arms, or have no outcomes on " << p.primary_split << ".\n\n";
  }
  md << "| a | b | factor that differs | split | seeds x episodes | Δ success [95 %] | p | adjusted p | Δ score [95 %] "
     << "| verdict |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    md << "| " << (r.primary ? "**" + label(r.comparison.a) + "**" : label(r.comparison.a)) << " | "
       << label(r.comparison.b) << " | " << r.comparison.factor << " | " << r.split << " | " << r.success.seeds
       << " x " << r.success.episodes << (r.success.unit == "episodes" ? " (episodes)" : "") << " | "
       << effect_text(r.success) << " | " << p_text(r.success.p_value) << " | "
       << (r.primary ? "(primary)" : p_text(r.adjusted_p)) << " | " << effect_text(r.score) << " | " << r.verdict
       << " |\n";
  }
  // The paper's claims this run tests.
  md << "\n## The paper's claims\n\nReproduced / contradicted: significant in the claimed / the opposite direction "
     << "(the primary at 5 %, the others after Holm); below the paper's effect: not significant, and even the "
     << "unadjusted 95 % interval lies short of an effect of " << fmt(p.paper_effect) << " (study.paper_effect, the "
     << "paper's smallest in-distribution gain in absolute success here); not testable at this power: not "
     << "significant and the unadjusted interval still holds that effect (or the differences have no spread); not "
     << "testable (one seed): the row has a single training seed.\n\n"
     << "| claim | split | Δ success [95 %] | adjusted p | verdict |\n|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    if (r.comparison.claim_sign == 0) continue;
    md << "| " << r.comparison.claim << " | " << r.split << " | " << effect_text(r.success) << " | "
       << p_text(r.adjusted_p) << " | " << r.verdict << " |\n";
  }
  // A forest of the effects on success by split.
  std::vector<BarSeries> series;
  for (const auto& c : study_comparisons(bases)) {
    BarSeries b{c.a + " - " + c.b, {}, {}, {}};
    bool any = false;
    for (const auto& split : p.splits) {
      auto it = std::find_if(rows.begin(), rows.end(), [&](const ComparisonRow& r) {
        return r.comparison.a == c.a && r.comparison.b == c.b && r.split == split;
      });
      const bool found = it != rows.end();
      any = any || found;
      b.value.push_back(found ? it->success.estimate : 0);
      b.lower.push_back(found ? std::max(-1.0, it->success.ci.lower) : 0);
      b.upper.push_back(found ? std::min(1.0, it->success.ci.upper) : 0);
    }
    if (any) series.push_back(b);
  }
  if (!series.empty()) {
    plot_bars(fs::join(figures, "effects.png"),
              {"effect on success, a - b (95% interval over training seeds)", "effect", p.splits, -0.6, 0.6, 1200, 550},
              series);
    md << "\n![effects](figures/effects.png)\n";
  }
}

// Sighted against blind (black images) evaluations of the same checkpoints.
void write_blind_section(std::ostringstream& md, const Plan& p, const std::vector<ArmOutcomes>& sighted,
                         const std::vector<ArmOutcomes>& blind) {
  std::ostringstream table;
  for (const auto& b : blind) {
    const ArmOutcomes* s = find_outcomes(sighted, b.arm.name);
    if (!s) continue;
    for (const auto& split : p.splits) {
      if (!b.success.count(split) || b.success.at(split).empty() || !s->success.count(split)) continue;
      const auto e = eval::paired_effect(s->success.at(split), b.success.at(split));
      table << "| " << b.arm.label << " | " << split << " | " << e.seeds << " x " << e.episodes << " | "
            << fmt(seed_mean(eval::SeedOutcomes(s->success.at(split).begin(),
                                                s->success.at(split).begin() + e.seeds)).mean)
            << " | " << fmt(seed_mean(b.success.at(split)).mean) << " | " << effect_text(e) << " | "
            << p_text(e.p_value) << " |\n";
    }
  }
  if (table.str().empty()) return;
  md << "\n## Blind baseline\n\nThe same checkpoints with every camera image black at evaluation (study.blind_arms, "
     << "first study.blind_seeds seeds): what the policy owes to vision. Sighted minus blind, paired by seed and "
     << "episode.\n\n| arm | split | seeds x episodes | sighted | blind | sighted - blind [95 %] | p |\n"
     << "|---|---|---|---|---|---|---|\n"
     << table.str();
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
  md << "\n## Transfer diagnostics\n\nPer co-trained arm (training seed 0) and shared module group: the norm of the other embodiment's "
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
  md << "\n## Held-out losses\n\nEach arm's training seed 0 at its last step, on frames of study.heldout_episodes episodes per embodiment no arm "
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
void write_stage_section(std::ostringstream& md, const Plan& p, const std::vector<StudyArm>& bases,
                         const std::vector<ArmResult>& results) {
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
  for (const auto& base : bases) {  // every training seed of the arm together
    std::vector<int64_t> all(S + 1, 0), id(S + 1, 0);
    bool any = false;
    for (const auto& r : results) {
      if (base_name(r.arm) != base.name) continue;
      for (const auto& split : p.splits) {
        const std::string csv = fs::join(p.eval(r.arm.name, split), "episodes.csv");
        if (!fs::exists(csv)) continue;
        for (double stage : train::read_metrics_csv(csv).at("stage")) {
          const int s = std::clamp(static_cast<int>(stage), 0, S);
          ++all[s];
          if (split == p.splits.front()) ++id[s];
        }
        any = true;
      }
    }
    if (!any) continue;
    row(base.label, p.splits.front(), id);
    row(base.label, "all splits", all);
  }
  md << "\n## How far the episodes got\n\nEpisodes of every training seed by the last sub-task stage they "
     << "completed (0: none), on the " << p.splits.front() << " split and over every split; then the fraction that completed the first stage (" << names.front()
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
    const int64_t steps = run::latest_step(p.run(r.arm.name));
    if (steps != p.train_steps) odd += (odd.empty() ? "" : ", ") + r.arm.name + " " + std::to_string(steps);
  }
  return std::to_string(p.train_steps) + " steps per arm" + (odd.empty() ? "" : " (except: " + odd + ")");
}

}  // namespace

std::vector<ArmOutcomes> read_outcomes(const Plan& p, const std::vector<StudyArm>& bases,
                                       const std::vector<ArmResult>& results, bool blind) {
  std::vector<ArmOutcomes> out;
  std::map<std::pair<std::string, int>, std::vector<double>> episode_seeds;  // (split, seed k) -> episodes
  for (const auto& base : bases) {
    ArmOutcomes a;
    a.arm = base;
    for (const auto& split : p.splits) {
      std::map<int, std::pair<std::vector<double>, std::vector<double>>> by_seed;
      for (const auto& r : results) {
        if (base_name(r.arm) != base.name) continue;
        // Only the evaluations this invocation made current (finish() fills r.split, r.blind):
        // a blind folder left from an earlier selection or checkpoint is not read.
        if (!(blind ? r.blind : r.split).count(split)) continue;
        const std::string csv = fs::join(p.eval(r.arm.name, split, blind), "episodes.csv");
        const auto table = train::read_metrics_csv(csv);
        check(table.count("success") && table.count("score") && table.count("seed"), csv,
              ": no seed, success or score column");
        // Episode pairing: seed k of every arm ran the same episode seeds in the same order.
        const auto key = std::make_pair(split, r.arm.train_seed);
        auto [known, fresh] = episode_seeds.emplace(key, table.at("seed"));
        check(fresh || known->second == table.at("seed"), csv, ": episode seeds differ from ",
              "another arm's at training seed ", r.arm.train_seed, ": the evaluations do not pair");
        by_seed[r.arm.train_seed] = {table.at("success"), table.at("score")};
      }
      // Seeds 0 .. n-1 in order (pairing is by seed index): a gap ends the rows, said aloud.
      int k = 0;
      for (; by_seed.count(k); ++k) {
        a.success[split].push_back(by_seed.at(k).first);
        a.score[split].push_back(by_seed.at(k).second);
      }
      if (static_cast<int>(by_seed.size()) > k)
        log_warn("study: ", base.name, "/", split, (blind ? " (blind)" : ""), ": training seed ", k,
                 " has no evaluation; the seeds after it are left out of the comparisons");
    }
    out.push_back(a);
  }
  return out;
}

std::string write_report(const Plan& p, const std::vector<StudyArm>& bases, const std::vector<ArmResult>& all,
                         double seconds) {
  // The per-run sections (curves, diagnostics, embeddings, world samples) show each arm's first seed.
  std::vector<ArmResult> results;
  for (const auto& r : all)
    if (r.arm.train_seed == 0) results.push_back(r);
  std::string placements;
  for (const auto& split : p.splits)
    placements += (placements.empty() ? "" : ", ") + split + " " + fmt(p.split_placement(split));
  std::ostringstream md;
  md << "# Study: " << p.task << " (configs/" << std::filesystem::path(p.config.file()).filename().string() << ")\n\n"
     << "Robot lab demos: " << p.robot_episodes << "; human in-the-wild: " << p.wild_episodes
     << "; human unaligned: " << p.unaligned_episodes << "; in-domain human: " << p.indomain_episodes
     << ". Object placement ranges (of the task's): robot data " << fmt(p.placement) << " (study.placement), human data "
     << fmt(p.human_placement) << " (study.human_placement); splits: " << placements << ". Evaluation: "
     << p.eval_episodes << " episodes per split and training seed; seed k of every arm runs the same block, the "
     << "split's seeds base + k x " << p.eval_episodes << " onwards (sim::split_seeds bases: id 1000000, ood "
     << "2000000, wild 3000000, wide 4000000; calibration and the pilot use calib, from 8000000). Splits: id (the robot data's lab scenes), wild (the in-the-wild scenes and cups of the wild "
     << "human data, never in the robot's), ood (fully novel: unseen cups, or novel tables and heights, outside the "
     << "human data too), wide (the lab scenes with objects over the wide placement range: spatial generalisation). "
     << "Training seeds: " << p.seeds << " per arm (study.seeds; seed k trains with seed " << p.seed << " + k), "
     << p.control_seeds << " per one-factor control (study.control_seeds); " << trained_steps(p, all)
     << "; loss weighting " << p.loss_weighting << ", batch " << p.robot_batch << " robot + " << p.human_batch
     << " of the other embodiment. Wall time of this invocation: " << format_duration(seconds) << ".\n";
  const auto outcomes = read_outcomes(p, bases, all, false);
  const std::string figures = fs::join(p.dir, "figures");
  fs::ensure_dir(figures);
  write_effects_section(md, p, bases, outcomes, figures);
  write_seed_table(md, outcomes, p.splits);
  write_blind_section(md, p, outcomes, read_outcomes(p, bases, all, true));
  // Figures: score and success per arm and split, mean over seeds with 95 % intervals over seeds.
  for (const char* what : {"score", "success"}) {
    std::vector<BarSeries> series;
    for (const auto& a : outcomes) {
      BarSeries b{a.arm.label, {}, {}, {}};
      for (const auto& split : p.splits) {
        const auto& y = std::string(what) == "score" ? a.score : a.success;
        const auto m = y.count(split) && !y.at(split).empty() ? seed_mean(y.at(split)) : eval::MeanInterval{};
        b.value.push_back(m.mean);
        b.lower.push_back(m.interval.lower);
        b.upper.push_back(m.interval.upper);
      }
      series.push_back(b);
    }
    BarPlot plot{std::string(what == std::string("score") ? "normalised score" : "success rate") +
                     " (mean over training seeds, 95% interval over seeds)",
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
  plot_lines(fs::join(figures, "action_loss.png"), {"action loss per arm (training seed 0)", "step", "action loss", true}, curves);
  md << "\n![action loss](figures/action_loss.png)\n";
  write_transfer_section(md, p, results, figures);
  write_stage_section(md, p, bases, all);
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
       << "rerun skipped add nothing; `eval <arm>/calib` stages are the pilot's); this invocation: " << runtime_threads() << " intra-op threads, "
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
  md << "\n## Trunk embeddings\n\nTraining seed 0 of each co-trained arm. Mean of the trunk's action-token outputs for "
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
  md << "\n## World-head samples\n\nTraining seed 0 of each WAM arm. Held-out variance explained: 1 - MSE / variance of the target, with the "
     << "mean of 4 samples as the prediction, over frames of study.heldout_episodes episodes no arm trained on "
     << "(" << p.heldout_episodes << " per embodiment; robot: lab; human: wild default style, also for the unaligned arms; point-track targets: known points only); 0 = no "
     << "better than predicting the mean target. Shuffled-token gap: the same frames with each sample's head given "
     << "the next sample's trunk tokens (its own queries and noise), (MSE shuffled - MSE) / variance with a 95 % "
     << "interval over frames: a head that reads the observation has a gap above 0, one that ignores it none. "
     << "By part (3D flow, tracks that record it): the variance explained on the query points of the static "
     << "scene, the task objects and the agent's own body, each about that part's mean flow: a head that only "
     << "predicts its own arm explains the agent part and not the object part. "
     << "Training samples of each embodiment, the head's sample (" 
     << p.world_sampler_steps << " integration steps) next to its target; "
     << "MSE in the target's units.\n\n";
  for (const auto& r : results) {
    if (!r.analysis.contains("world")) continue;
    md << "- " << r.arm.label << ": MSE " << fmt_sig(r.analysis["world"]["mse"].get<double>());
    if (r.analysis["world"].contains("heldout")) {
      md << "; held-out variance explained";
      for (const auto& [e, f] : r.analysis["world"]["heldout"].items()) {
        md << " " << e << " " << fmt(f["explained"].get<double>(), 3) << " (" << f["samples"].get<int>() << " frames";
        if (f.contains("gap"))
          md << "; shuffled-token gap " << signed_fmt(f["gap"].get<double>(), 3) << " [" << signed_fmt(f["gap_ci95"][0].get<double>(), 3)
             << ", " << signed_fmt(f["gap_ci95"][1].get<double>(), 3) << "]";
        if (f.contains("parts")) {
          md << "; by part:";
          for (const auto& [part, v] : f["parts"].items())
            md << " " << part << " "
               << (v["explained"].is_number() ? fmt(v["explained"].get<double>(), 3)
                                              : "no motion, MSE " + fmt_sig(v["mse"].get<double>()))
               << " (" << v["points"].get<int64_t>() << " points)";
        }
        md << ")";
      }
    }
    md << "\n\n  !["
       << r.arm.name << " world samples](" << r.analysis["world"]["figure"].get<std::string>() << ")\n";
  }

  std::string path = fs::join(p.dir, "report.md");
  fs::write_text_atomic(path, md.str());
  return path;
}

std::string write_pilot_report(const Plan& p, const std::vector<StudyArm>& bases,
                               const std::vector<ArmResult>& results, double seconds) {
  const auto outcomes = read_outcomes(p, bases, results, false);
  const std::string split = p.splits.front();  // calib
  const ArmOutcomes* a = find_outcomes(outcomes, p.primary_a);
  const ArmOutcomes* b = find_outcomes(outcomes, p.primary_b);
  check(a && b && a->success.count(split) && b->success.count(split) && !a->success.at(split).empty() &&
            !b->success.at(split).empty(),
        p.dir, ": the pilot has no calibration outcomes of ", p.primary_a, " and ", p.primary_b);
  const auto pc = eval::pair_components(a->success.at(split), b->success.at(split));
  const auto effect = eval::paired_effect(a->success.at(split), b->success.at(split));
  const std::vector<double> effects{0.05, 0.08, 0.10, 0.12, 0.15, 0.20};
  const std::vector<int> episodes{50, 100, 200, 400};
  nlohmann::json j;
  auto components = [](const eval::Components& c) {
    return nlohmann::json{{"seeds", c.seeds},
                          {"episodes", c.episodes},
                          {"mean", c.mean},
                          {"sigma_episode", c.sigma_episode},
                          {"sigma_seed", c.sigma_seed},
                          {"sigma_seed_upper80", c.sigma_seed_upper}};
  };
  j["arms"] = {{p.primary_a, components(pc.a)}, {p.primary_b, components(pc.b)}};
  j["split"] = split;
  j["episode_correlation"] = pc.episode_correlation;
  j["difference"] = {{"sigma_episode", pc.sigma_d_episode},
                     {"sigma_seed", pc.sigma_d_seed},
                     {"sigma_seed_upper80", pc.sigma_d_seed_upper},
                     {"effect", effect.estimate},
                     {"ci95", {effect.ci.lower, effect.ci.upper}},
                     {"p", effect.p_value}};
  std::ostringstream md;
  md << "# Pilot: " << p.task << " (configs/" << std::filesystem::path(p.config.file()).filename().string() << ")\n\n"
     << "What sizes the study: the primary comparison's arms (" << a->arm.label << " vs " << b->arm.label << ", "
     << "study.primary) on " << pc.a.seeds << " training seeds (study.pilot.seeds), seed k of both arms on the same "
     << "block of " << pc.a.episodes << " calibration episodes, its own (split calib, seeds from 8000000 that no "
     << "split uses: nothing here touches an evaluation seed). The runs are the study's own (seed k of an arm is "
     << "the same run in both). "
     << "Wall time of this invocation: " << format_duration(seconds) << ".\n\n"
     << "| arm | seeds x episodes | mean success | sigma_episode | sigma_seed | sigma_seed, 80 % upper |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto* arm : {a, b}) {
    const auto c = eval::variance_components(arm->success.at(split));
    md << "| " << arm->arm.label << " | " << c.seeds << " x " << c.episodes << " | " << fmt(c.mean, 3) << " | "
       << fmt(c.sigma_episode, 3) << " | " << fmt(c.sigma_seed, 3) << " | " << fmt(c.sigma_seed_upper, 3) << " |\n";
  }
  md << "\nWithin-seed correlation of the two arms' outcomes on the same episode seed: "
     << fmt(pc.episode_correlation, 3) << ". The paired difference per seed: per-episode sd "
     << fmt(pc.sigma_d_episode, 3) << ", seed component " << fmt(pc.sigma_d_seed, 3) << " (80 % upper bound "
     << fmt(pc.sigma_d_seed_upper, 3) << "; " << pc.a.seeds << " seeds pin a standard deviation only to within a "
     << "factor of about 2 either way, so the design is sized from the bound). The pilot's own effect on calib: "
     << effect_text(effect) << " (p " << p_text(effect.p_value) << "; not a finding: the pilot is for sizing).\n\n"
     << "Training seeds per arm needed to detect an effect (absolute success) with 80 % power at 5 % two-sided, by "
     << "episodes per split, from the upper bound (and, in brackets, from the point estimate):\n\n| effect |";
  for (int e : episodes) md << " " << e << " episodes |";
  md << "\n|---|";
  for (size_t i = 0; i < episodes.size(); ++i) md << "---|";
  md << "\n";
  nlohmann::json sizing = nlohmann::json::array();
  auto seeds_text = [](int n) { return n > 0 ? std::to_string(n) : std::string(">1000"); };
  for (double d : effects) {
    md << "| " << fmt(d) << " |";
    for (int e : episodes) {
      const int upper = eval::seeds_needed(pc.sigma_d_seed_upper, pc.sigma_d_episode, e, d);
      const int point = eval::seeds_needed(pc.sigma_d_seed, pc.sigma_d_episode, e, d);
      md << " " << seeds_text(upper) << " (" << seeds_text(point) << ") |";
      sizing.push_back({{"effect", d}, {"episodes", e}, {"seeds_upper", upper}, {"seeds_point", point}});
    }
    md << "\n";
  }
  j["sizing"] = sizing;
  md << "\nMinimum detectable effect by seeds at 100 episodes (upper bound): ";
  nlohmann::json mde = nlohmann::json::object();
  for (int s : {4, 6, 8, 10, 12, 16, 20}) {
    const double m = eval::minimum_detectable_effect(pc.sigma_d_seed_upper, pc.sigma_d_episode, s, 100);
    md << (s == 4 ? "" : ", ") << s << " seeds " << fmt(m, 3);
    mde[std::to_string(s)] = m;
  }
  j["mde_100_episodes"] = mde;
  md << ".\n";
  const std::string path = fs::join(p.dir, "pilot.md");
  fs::write_text_atomic(fs::join(p.dir, "pilot.json"), j.dump(2) + "\n");
  fs::write_text_atomic(path, md.str());
  return path;
}

}  // namespace egowam::pipeline::study
