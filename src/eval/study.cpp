#include "egowam/eval/study.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/data/dataset.h"
#include "egowam/data/relabel.h"
#include "egowam/eval/analysis.h"
#include "egowam/eval/bounds.h"
#include "egowam/eval/plot.h"
#include "egowam/eval/rollout.h"
#include "egowam/sim/collect.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/pretrain.h"
#include "egowam/train/metrics_log.h"
#include "egowam/train/trainer.h"

namespace egowam::eval {
namespace {

const std::vector<StudyArm>& all_arms() {
  static const std::vector<StudyArm> arms = {
      {"bc_robot", "BC (robot only)", "none", "", false},
      {"bc_robot_s1", "BC (robot only), seed 2", "none", "", false, 1, "bc_robot"},
      {"bc_relabel", "BC + relabelled robot (control)", "none", "relabel", false},
      {"bc_wild", "BC + wild human", "none", "wild", false},
      {"bc_wild_s1", "BC + wild human, seed 2", "none", "wild", false, 1, "bc_wild"},
      {"wam_pixel_wild", "WAM-Pixel + wild human", "pixel", "wild", false},
      {"wam_pixelpt_wild", "WAM-Pixel-PT + wild human", "pixel", "wild", true},
      {"wam_dino_wild", "WAM-DINO + wild human", "dino", "wild", false},
      {"wam_flow3d_wild", "WAM-3D-Flow + wild human", "flow3d", "wild", false},
      {"bc_unaligned", "BC + unaligned human", "none", "unaligned", false},
      {"wam_flow3d_unaligned", "WAM-3D-Flow + unaligned human", "flow3d", "unaligned", false},
      {"bc_indomain", "BC + in-domain human", "none", "indomain", false},
      {"wam_pixel_indomain", "WAM-Pixel + in-domain human", "pixel", "indomain", false},
      {"wam_dino_indomain", "WAM-DINO + in-domain human", "dino", "indomain", false},
      {"wam_flow3d_indomain", "WAM-3D-Flow + in-domain human", "flow3d", "indomain", false},
  };
  return arms;
}

// Study-wide settings from `study.*`.
struct Plan {
  Config config;
  std::string dir, task;
  int robot_episodes = 0, indomain_episodes = 0, wild_episodes = 0, unaligned_episodes = 0;
  int eval_episodes = 0, eval_videos = 0, image_size = 0, tracks = 0;
  double eval_max_duration_s = 0;
  double placement = 1.0;  // study.placement: object placement range scale for data and evaluation
  uint64_t seed = 0;
  std::vector<std::string> splits{"id", "wild", "ood"};  // study.splits

  std::string dataset(const std::string& name) const { return fs::join(fs::join(dir, "data"), name); }
  /// The dataset of a second-embodiment regime: human_<regime>, or robot_relabel.
  std::string regime_dataset(const std::string& regime) const {
    return dataset(regime == "relabel" ? "robot_relabel" : "human_" + regime);
  }
  std::string encoder(const std::string& name) const { return fs::join(fs::join(dir, "encoders"), name + ".safetensors"); }
  std::string run(const std::string& arm) const { return fs::join(fs::join(dir, "runs"), arm); }
  std::string eval(const std::string& arm, const std::string& split) const {
    return fs::join(fs::join(dir, "eval"), arm + "_" + split);
  }
};

Plan make_plan(const StudyOptions& options) {
  Plan p;
  p.config = Config::load(options.preset);
  p.config.apply_overrides(options.overrides);
  const Config& c = p.config;
  p.task = options.task;
  std::string preset_name = std::filesystem::path(options.preset).stem().string();
  p.dir = options.out.empty() ? fs::join("study", preset_name + "-" + options.task) : options.out;
  p.robot_episodes = c.get<int>("study.robot_episodes", 4);
  p.indomain_episodes = c.get<int>("study.human_indomain_episodes", p.robot_episodes);
  p.wild_episodes = c.get<int>("study.human_wild_episodes", 10 * p.robot_episodes);
  p.unaligned_episodes = c.get<int>("study.human_unaligned_episodes", p.wild_episodes);
  p.eval_episodes = c.get<int>("study.eval_episodes", 20);
  if (c.has("study.splits")) p.splits = c.get<std::vector<std::string>>("study.splits");
  for (const auto& s : p.splits)
    check(s == "id" || s == "wild" || s == "ood", c.source(), ": study.splits has '", s, "' (id | wild | ood)");
  check(!p.splits.empty() && p.splits.front() == "id", c.source(), ": study.splits must start with id");
  p.eval_videos = c.get<int>("study.eval_videos", 1);
  p.eval_max_duration_s = c.get<double>("study.eval_max_duration_s", 0.0);  // <= 0: the task's limit
  p.image_size = c.get<int>("study.image_size", 64);
  p.tracks = c.get<int>("study.tracks", 256);
  p.placement = c.get<double>("study.placement", 1.0);
  check(p.placement >= 0 && p.placement <= 1, c.source(), ": study.placement = ", p.placement, " must be in [0, 1]");
  p.seed = c.get<uint64_t>("seed", 0);
  check(p.robot_episodes > 0, c.source(), ": study.robot_episodes = ", p.robot_episodes, " must be positive");
  check(p.eval_episodes > 0, c.source(), ": study.eval_episodes = ", p.eval_episodes, " must be positive");
  return p;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Appends one stage that did work to <study>/timings.json: the study's compute time summed over
// invocations (a resumed stage adds its second part; skipped stages add nothing).
void record_stage(const Plan& p, const std::string& stage, double seconds) {
  const std::string path = fs::join(p.dir, "timings.json");
  nlohmann::json j = fs::exists(path) ? nlohmann::json::parse(fs::read_text(path)) : nlohmann::json::object();
  if (!j.contains("stages")) j["stages"] = nlohmann::json::array();
  j["stages"].push_back({{"stage", stage}, {"seconds", seconds}});
  fs::write_text_atomic(path, j.dump(2) + "\n");
}

// Runs one stage that does work and records its time (not when it throws).
template <typename F>
auto timed(const Plan& p, const std::string& stage, F&& run) {
  const auto start = std::chrono::steady_clock::now();
  auto result = run();
  record_stage(p, stage, seconds_since(start));
  return result;
}

// Collects a dataset unless its manifest (written last) is there.
void ensure_dataset(const Plan& p, const std::string& name, const std::string& embodiment, const std::string& style,
                    const std::string& scenes, int episodes, uint64_t seed) {
  std::string dir = p.dataset(name);
  if (fs::exists(fs::join(dir, "manifest.json"))) {
    const int64_t have = data::Dataset::open({dir}).size();
    const std::string settings = fs::join(dir, "collect.json");
    const double placement = fs::exists(settings) ? nlohmann::json::parse(fs::read_text(settings)).value("placement", 1.0) : 1.0;
    if (have == episodes && placement == p.placement) {
      log_info("study: dataset ", name, " complete, skipped");
      return;
    }
    log_warn("study: dataset ", name, " has ", have, " episodes at placement ", placement, ", the preset asks for ",
             episodes, " at ", p.placement, ": collecting anew");
  }
  sim::CollectOptions o;
  o.task = p.task;
  o.embodiment = embodiment;
  o.style = style;
  o.scenes = scenes;
  o.episodes = episodes;
  o.out = dir;
  o.overwrite = true;
  o.seed = seed;
  o.record.image_size = p.image_size;
  o.record.wrist = embodiment == "robot";
  o.record.tracks.num_points = p.tracks;
  o.placement = p.placement;
  auto summary = sim::collect(o);
  record_stage(p, "collect " + name, summary.seconds);
  log_info("study: dataset ", name, ": ", summary.successes, " episodes, ", summary.failures, " failed demos dropped, ",
           std::setprecision(3), summary.seconds_per_episode(), " s/episode");
}

// The relabel control's data: as many robot lab episodes as the robot's dataset, from other
// seeds, relabelled as embodiment 'relabel' (collected into robot_other, then copied).
void ensure_relabel(const Plan& p) {
  const std::string dir = p.regime_dataset("relabel");
  const std::string settings = fs::join(dir, "collect.json");
  if (fs::exists(fs::join(dir, data::kManifestName)) && fs::exists(settings)) {
    const auto j = nlohmann::json::parse(fs::read_text(settings));
    if (data::Dataset::open({dir}).size() == p.robot_episodes && j.value("placement", 1.0) == p.placement) {
      log_info("study: dataset robot_relabel complete, skipped");
      return;
    }
  }
  ensure_dataset(p, "robot_other", "robot", "default", "lab", p.robot_episodes,
                 derive_seed(p.seed, "study/relabel") % 1000000);
  const auto start = std::chrono::steady_clock::now();
  if (fs::exists(settings)) std::filesystem::remove(settings);  // incomplete until rewritten below
  data::RelabelOptions o;
  o.embodiment = "relabel";
  o.overwrite = true;
  data::relabel_dataset(p.dataset("robot_other"), dir, o);
  // collect.json last: it marks the copy complete with the settings it was collected under.
  fs::write_text_atomic(settings, fs::read_text(fs::join(p.dataset("robot_other"), "collect.json")));
  record_stage(p, "relabel robot_relabel", seconds_since(start));
}

// The config of one arm: the preset plus the arm's head and data.
Config arm_config(const Plan& p, const StudyArm& arm) {
  Config c = p.config;
  c.set("train.data.robot", p.dataset("robot"));
  if (arm.train_seed != 0) c.set("seed", p.seed + static_cast<uint64_t>(arm.train_seed));
  if (arm.human == "relabel") {
    // The control: the relabelled robot episodes as a second embodiment with the robot's
    // stems (its own copies), horizon and the human's batch size; no human data.
    c.set("train.data.relabel", p.regime_dataset("relabel"));
    YAML::Node two(YAML::NodeType::Map);
    two["robot"] = YAML::Clone(p.config.root()["model"]["embodiments"]["robot"]);
    two["relabel"] = YAML::Clone(p.config.root()["model"]["embodiments"]["robot"]);
    c.set_node("model.embodiments", two);
    c.set("data.horizon_s.relabel", c.get<double>("data.horizon_s.robot", 1.5));
    c.set("train.batch.relabel", c.get<int64_t>("train.batch.human", 8));
  } else if (!arm.human.empty()) {
    c.set("train.data.human", p.regime_dataset(arm.human));
  } else {
    // Robot-only: the model gets only the robot's stems.
    YAML::Node robot_only(YAML::NodeType::Map);
    robot_only["robot"] = YAML::Clone(p.config.root()["model"]["embodiments"]["robot"]);
    c.set_node("model.embodiments", robot_only);
  }
  c.set("model.world.head", arm.head);
  c.set("targets.pixel.weights", p.encoder("vae"));
  c.set("targets.dino.weights", p.encoder("dino"));
  if (arm.pretrained_head) c.set("model.world.init_from", train::latest_checkpoint(p.run("pixel_pretrain")));
  return c;
}

bool run_complete(const Plan& p, const std::string& run, int64_t steps) {
  std::string latest = fs::join(fs::join(p.run(run), "checkpoints"), "latest");
  if (!fs::exists(latest)) return false;
  std::string name = fs::read_text(latest);
  return name.find("step_") == 0 && std::stoll(name.substr(5)) >= steps;
}

// Trains runs/<run> to `steps` unless it is there: resumes one with a checkpoint, restarts
// one without (from the config `make_config` builds).
void ensure_run(const Plan& p, const std::string& run, int64_t steps, const std::function<Config()>& make_config,
                const std::string& what) {
  const std::string dir = p.run(run);
  if (run_complete(p, run, steps)) {
    log_info("study: ", what, " trained, skipped");
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  if (fs::exists(fs::join(fs::join(dir, "checkpoints"), "latest"))) {
    train::resume(dir, {"train.stop_after=0"});
  } else {
    if (fs::exists(dir)) std::filesystem::remove_all(dir);  // started, no checkpoint
    log_info("study: training ", what);
    train::train(make_config(), dir);
  }
  record_stage(p, "train " + run, seconds_since(start));
}

// Pixel-PT's video-prediction pretraining: the pixel head (with the trunk and stems) trained
// on the world loss alone over the robot data and every human regime of the study.
void ensure_pixel_pretrain(const Plan& p, const std::set<std::string>& humans) {
  const int64_t steps = p.config.get<int64_t>("study.pixel_pretrain_steps", p.config.get<int64_t>("train.steps", 1000));
  ensure_run(p, "pixel_pretrain", steps, [&] {
    Config c = p.config;
    c.set("train.data.robot", p.dataset("robot"));
    YAML::Node human_dirs(YAML::NodeType::Sequence);
    for (const auto& h : humans)
      if (h != "relabel") human_dirs.push_back(p.regime_dataset(h));
    if (human_dirs.size() > 0) c.set_node("train.data.human", human_dirs);
    c.set("train.steps", steps);
    c.set("model.world.head", "pixel");
    c.set("model.action_weight", 0.0);
    c.set("targets.pixel.weights", p.encoder("vae"));
    return c;
  }, "the pixel video-prediction pretraining for Pixel-PT");
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << v;
  return out.str();
}

struct ArmResult {
  StudyArm arm;
  std::map<std::string, nlohmann::json> split;  // split -> summary.json
  nlohmann::json analysis;                      // analysis/<arm>.json (embedding, world samples)
};

// Trunk-embedding projection (co-trained arms) and world-head samples (WAM arms) of one arm,
// computed once into analysis/<arm>.json and figures/{embed,world}_<arm>.png.
nlohmann::json analyse_arm(const Plan& p, const StudyArm& arm) {
  const std::string path = fs::join(fs::join(p.dir, "analysis"), arm.name + ".json");
  if (fs::exists(path)) return nlohmann::json::parse(fs::read_text(path));
  const auto start = std::chrono::steady_clock::now();
  const std::string figures = fs::join(p.dir, "figures");
  fs::ensure_dir(figures);
  fs::ensure_dir(fs::join(p.dir, "analysis"));
  nlohmann::json j = nlohmann::json::object();
  if (!arm.human.empty()) {
    auto e = embedding_projection(p.run(arm.name), p.config.get<int64_t>("study.embed_points", 200),
                                  p.config.get<int>("study.embed_k", 10), fs::join(figures, "embed_" + arm.name + ".png"),
                                  p.seed);
    j["embedding"] = {{"points_per_embodiment", e.points_per_embodiment}, {"k", e.k},
                      {"other_fraction", e.other_fraction}, {"mixing", e.mixing},
                      {"centred_mixing", e.centred_mixing}, {"phase_gap", e.phase_gap},
                      {"explained", {e.explained[0], e.explained[1]}}, {"figure", "figures/embed_" + arm.name + ".png"}};
  }
  if (arm.head != "none") {
    double mse = world_samples(p.run(arm.name), p.config.get<int>("study.world_samples", 4),
                               fs::join(figures, "world_" + arm.name + ".png"), p.seed);
    j["world"] = {{"mse", mse}, {"figure", "figures/world_" + arm.name + ".png"}};
    // The fraction of its target's variance the head explains on frames no arm trained on.
    std::map<std::string, std::vector<std::string>> heldout{{"robot", {p.dataset("heldout_robot")}}};
    if (!arm.human.empty() && arm.human != "relabel") heldout["human"] = {p.dataset("heldout_human_wild")};
    const auto fit = world_fit(p.run(arm.name), heldout, p.config.get<int>("study.heldout_samples", 64), 4, p.seed);
    for (const auto& [embodiment, f] : fit)
      j["world"]["heldout"][embodiment] = {{"explained", f.explained}, {"mse", f.mse}, {"variance", f.variance},
                                           {"samples", f.samples}};
  }
  fs::write_text_atomic(path, j.dump(2) + "\n");
  record_stage(p, "analyse " + arm.name, seconds_since(start));
  return j;
}

// Whether the interval of a beats b's (non-overlapping 95 % score intervals).
std::string compare(const nlohmann::json& a, const nlohmann::json& b) {
  double a_lo = a["score_ci95"][0], a_hi = a["score_ci95"][1], b_lo = b["score_ci95"][0], b_hi = b["score_ci95"][1];
  if (a_lo > b_hi) return "supports";
  if (a_hi < b_lo) return "contradicts";
  return "cannot separate";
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
      const Interval cp = clopper_pearson_interval(k, n);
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

std::string write_report(const Plan& p, const std::vector<ArmResult>& results, double seconds) {
  std::ostringstream md;
  md << "# Study: " << p.task << " (configs/" << std::filesystem::path(p.config.source()).filename().string() << ")\n\n"
     << "Robot lab demos: " << p.robot_episodes << "; human in-the-wild: " << p.wild_episodes
     << "; human unaligned: " << p.unaligned_episodes << "; in-domain human: " << p.indomain_episodes
     << ". Object placement ranges: " << fmt(p.placement) << " of the task's (study.placement), for every dataset and split"
     << ". Evaluation: " << p.eval_episodes << " fixed seeds per split (sim::split_seeds: id from 1000000, ood from "
     << "2000000, wild from 3000000; never used for calibration). Splits: id (the robot data's lab scenes), wild (the "
     << "in-the-wild scenes and cups of the wild human data, never in the robot's), ood (fully novel: unseen cups, or "
     << "novel tables and heights, outside the human data too). Success with one-sided 95 % lower bounds "
     << "(randomised UMA; Clopper-Pearson) and mean normalised sub-task score with a 95 % t-interval. "
     << "Training: " << p.config.get<int64_t>("train.steps", 0) << " steps per arm, seed "
     << p.seed << " for every arm (', seed 2' arms: " << p.seed + 1 << "); loss weighting "
     << p.config.get<std::string>("model.loss_weighting", "sample") << ", batch " << p.config.get<int64_t>("train.batch.robot", 8)
     << " robot + " << p.config.get<int64_t>("train.batch.human", 8) << " of the other embodiment. "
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
    md << ").\n\n| stage | time |\n|---|---|\n";
    for (const auto& [name, sec] : stages) md << "| " << name << " | " << format_duration(sec) << " |\n";
  }

  // Inside the models: embodiment mixing of trunk embeddings, world-head samples.
  md << "\n## Trunk embeddings\n\nMean of the trunk's action-token outputs for "
     << p.config.get<int64_t>("study.embed_points", 200) << " training samples per embodiment (spread evenly over "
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
     << "(robot: lab; human: wild default style, also for the unaligned arms; flow3d: known points only); 0 = no "
     << "better than predicting the mean target. Training samples of each embodiment, the head's sample (" 
     << p.config.get<int64_t>("model.world.steps", 10) << " integration steps) next to its target; "
     << "MSE in the target's units.\n\n";
  for (const auto& r : results) {
    if (!r.analysis.contains("world")) continue;
    md << "- " << r.arm.label << ": MSE " << fmt(r.analysis["world"]["mse"], 4);
    if (r.analysis["world"].contains("heldout")) {
      md << "; held-out variance explained";
      for (const auto& [e, f] : r.analysis["world"]["heldout"].items())
        md << " " << e << " " << fmt(f["explained"].get<double>(), 3) << " (" << f["samples"].get<int>() << " frames)";
    }
    md << "\n\n  !["
       << r.arm.name << " world samples](" << r.analysis["world"]["figure"].get<std::string>() << ")\n";
  }

  // The paper's findings, judged on the 95 % score intervals of this run.
  std::map<std::string, const ArmResult*> by_name;
  for (const auto& r : results) by_name[r.arm.name] = &r;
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
      const std::string c = strongest ? compare(sj(name, split), sj(o.c_str(), split))
                                      : compare(sj(o.c_str(), split), sj(name, split));
      if (c == "contradicts") above += (above.empty() ? "" : ", ") + by_name.at(o)->arm.label;
      if (c != "supports") separated_from_all = "cannot separate";
    }
    if (compared == 0) return std::string("not run");
    if (!above.empty()) return "contradicts (" + above + (strongest ? " above" : " below") + ")";
    return separated_from_all;
  };
  const std::vector<std::string> wild_arms = {"bc_wild", "wam_pixel_wild", "wam_pixelpt_wild", "wam_dino_wild",
                                              "wam_flow3d_wild"};
  md << "\n## Findings (judged on non-overlapping 95 % score intervals)\n\n";
  for (const auto& split : p.splits) {
    if (has("bc_wild")) {
      for (const char* wam : {"wam_dino_wild", "wam_flow3d_wild"}) {
        if (!has(wam)) continue;
        md << "- " << split << ": WAM co-training beats BC co-training with wild human data (" << by_name.at(wam)->arm.label
           << " vs BC + wild): " << compare(sj(wam, split), sj("bc_wild", split)) << ".\n";
      }
    }
    if (has("bc_unaligned") && has("bc_robot")) {
      md << "- " << split << ": unaligned human data drags BC below robot-only: "
         << compare(sj("bc_robot", split), sj("bc_unaligned", split)) << "; WAM-3D-Flow + unaligned at or above robot-only: "
         << (has("wam_flow3d_unaligned")
                 ? (compare(sj("bc_robot", split), sj("wam_flow3d_unaligned", split)) == "supports" ? "contradicts"
                                                                                                     : "does not contradict")
                 : "not run")
         << ".\n";
    }
  }
  auto has_split = [&](const std::string& s) { return std::find(p.splits.begin(), p.splits.end(), s) != p.splits.end(); };
  if (has("wam_dino_wild") && has_split("wild"))
    md << "- DINO strongest on the human-covered wild split (among the wild co-trained arms): "
       << extreme("wam_dino_wild", wild_arms, "wild", true) << ".\n";
  if (has("wam_dino_wild") && has_split("ood")) md << "- DINO strongest OOD (among the wild co-trained arms): " << extreme("wam_dino_wild", wild_arms, "ood", true) << ".\n";
  if (has("wam_flow3d_wild")) md << "- 3D flow strongest ID (among the wild co-trained arms): " << extreme("wam_flow3d_wild", wild_arms, "id", true) << ".\n";
  if (has("wam_pixel_wild")) {
    md << "- Pixel transfers weakest (id, among the WAM arms): "
       << extreme("wam_pixel_wild", {"wam_dino_wild", "wam_flow3d_wild"}, "id", false) << ".\n";
  }
  // The machinery control: co-training with zero embodiment gap must not hurt.
  if (has("bc_relabel") && has("bc_robot")) {
    for (const auto& split : p.splits) {
      const std::string c = compare(sj("bc_robot", split), sj("bc_relabel", split));
      md << "- " << split << " (control, not a paper finding): co-training with relabelled robot data (zero embodiment "
         << "gap) is not below robot-only BC: "
         << (c == "supports" ? "FAILS (relabel below robot-only on non-overlapping intervals: the co-training machinery "
                               "itself is wrong)"
                             : "holds (" + c + ")")
         << ".\n";
    }
  }
  // Not one of the paper's findings, but the baseline every co-training claim rests on.
  if (has("bc_robot")) {
    for (const auto& split : p.splits) {
      std::vector<std::string> below, above;
      for (const auto& o : wild_arms) {
        if (!has(o.c_str())) continue;
        const std::string c = compare(sj(o.c_str(), split), sj("bc_robot", split));
        if (c == "contradicts") below.push_back(by_name.at(o)->arm.label);
        if (c == "supports") above.push_back(by_name.at(o)->arm.label);
      }
      auto list = [](const std::vector<std::string>& v) {
        std::string out;
        for (const auto& x : v) out += (out.empty() ? "" : ", ") + x;
        return out.empty() ? std::string("none") : out;
      };
      md << "- " << split << " (not a paper finding): wild co-trained arms above robot-only BC: " << list(above)
         << "; below it: " << list(below) << ".\n";
    }
  }
  md << "\nNumbers are as measured in this run; 'cannot separate' means the 95 % intervals overlap.\n";
  std::string path = fs::join(p.dir, "report.md");
  fs::write_text_atomic(path, md.str());
  return path;
}

}  // namespace

std::vector<StudyArm> study_arms(const std::string& selection) {
  static const std::vector<std::string> core = {"bc_robot",        "bc_robot_s1",     "bc_relabel",
                                                "bc_wild",         "bc_wild_s1",      "wam_pixel_wild",
                                                "wam_dino_wild",   "wam_flow3d_wild", "bc_unaligned",
                                                "wam_flow3d_unaligned"};
  std::vector<StudyArm> out;
  if (selection == "all") return all_arms();
  std::vector<std::string> names;
  if (selection == "core") {
    names = core;
  } else {
    std::stringstream in(selection);
    for (std::string name; std::getline(in, name, ',');) names.push_back(name);
  }
  for (const auto& name : names) {
    auto it = std::find_if(all_arms().begin(), all_arms().end(), [&](const StudyArm& a) { return a.name == name; });
    if (it == all_arms().end()) {
      std::string known;
      for (const auto& a : all_arms()) known += " " + a.name;
      fail("study: unknown arm '", name, "'; arms: core, all,", known);
    }
    out.push_back(*it);
  }
  check(!out.empty(), "study: --arms selects no arm");
  return out;
}

StudyResult run_study(const StudyOptions& options) {
  auto start = std::chrono::steady_clock::now();
  auto arms = study_arms(options.arms);
  Plan p = make_plan(options);
  fs::ensure_dir(p.dir);
  p.config.save(fs::join(p.dir, "config.yaml"));
  std::set<std::string> humans, heads;
  for (const auto& a : arms) {
    if (!a.human.empty()) humans.insert(a.human);
    heads.insert(a.head);
  }

  // 1. Data: robot lab demos; human regimes as the arms need them.
  ensure_dataset(p, "robot", "robot", "default", "lab", p.robot_episodes, derive_seed(p.seed, "study/robot") % 1000000);
  if (humans.count("indomain")) ensure_dataset(p, "human_indomain", "human", "default", "lab", p.indomain_episodes, derive_seed(p.seed, "study/indomain") % 1000000);
  if (humans.count("wild")) ensure_dataset(p, "human_wild", "human", "default", "wild", p.wild_episodes, derive_seed(p.seed, "study/wild") % 1000000);
  if (humans.count("unaligned")) ensure_dataset(p, "human_unaligned", "human", "unaligned", "wild", p.unaligned_episodes, derive_seed(p.seed, "study/unaligned") % 1000000);
  if (humans.count("relabel")) ensure_relabel(p);
  // Held-out frames for the world heads' explained variance (never trained on).
  const bool any_head = std::any_of(arms.begin(), arms.end(), [](const StudyArm& a) { return a.head != "none"; });
  const int heldout = p.config.get<int>("study.heldout_episodes", 10);
  if (any_head) {
    ensure_dataset(p, "heldout_robot", "robot", "default", "lab", heldout, derive_seed(p.seed, "study/heldout_robot") % 1000000);
    if (humans.count("wild") || humans.count("unaligned") || humans.count("indomain"))
      ensure_dataset(p, "heldout_human_wild", "human", "default", "wild", heldout,
                     derive_seed(p.seed, "study/heldout_human") % 1000000);
  }

  // 2. Encoders (trained on all frames of the study's data) and their target caches.
  std::vector<std::string> datasets{p.dataset("robot")};
  for (const auto& h : humans)
    if (h != "relabel") datasets.push_back(p.regime_dataset(h));  // the control trains no encoder targets
  Config encoder_config = p.config;
  if (heads.count("pixel") && !fs::exists(p.encoder("vae"))) {
    auto report =
        timed(p, "pretrain vae", [&] { return targets::pretrain_vae(encoder_config, datasets, p.encoder("vae")); });
    log_info("study: VAE loss ", report.first_loss(), " -> ", report.last_loss());
  }
  if (heads.count("dino") && !fs::exists(p.encoder("dino"))) {
    auto report =
        timed(p, "pretrain dino", [&] { return targets::pretrain_dino(encoder_config, datasets, p.encoder("dino")); });
    log_info("study: DINO loss ", report.first_loss(), " -> ", report.last_loss(),
             report.collapse().empty() ? "" : "; the teacher collapsed (" + report.collapse() + ")");
  }
  Config target_config = p.config;
  target_config.set("targets.pixel.weights", p.encoder("vae"));
  target_config.set("targets.dino.weights", p.encoder("dino"));
  // Encoder targets only where an arm trains on them: the robot's data with every head, a
  // human regime's with its arms' heads (the Pixel-PT pretraining reads pixel on all of them).
  const bool pixel_pretrain = std::any_of(arms.begin(), arms.end(), [](const StudyArm& a) { return a.pretrained_head; });
  auto needs = [&](const std::string& head, const std::string& human) {
    if (head == "pixel" && pixel_pretrain) return true;
    return std::any_of(arms.begin(), arms.end(),
                       [&](const StudyArm& a) { return a.head == head && (human.empty() || a.human == human); });
  };
  std::vector<std::string> regimes{""};  // "" = the robot's data
  regimes.insert(regimes.end(), humans.begin(), humans.end());
  if (any_head) regimes.push_back("heldout");
  for (const auto& human : regimes) {
    std::vector<std::string> kinds;
    for (const char* head : {"pixel", "dino"})
      if (human == "heldout" ? heads.count(head) > 0 : needs(head, human)) kinds.push_back(head);
    if (human == "heldout") {
      for (const char* name : {"heldout_robot", "heldout_human_wild"}) {
        if (kinds.empty() || !fs::exists(fs::join(p.dataset(name), data::kManifestName))) continue;
        const auto t0 = std::chrono::steady_clock::now();
        auto prepared = targets::prepare_targets(target_config, p.dataset(name), kinds);
        if (prepared.computed + prepared.stale > 0) record_stage(p, std::string("prepare ") + name, seconds_since(t0));
      }
      continue;
    }
    const std::string dir = human.empty() ? p.dataset("robot") : p.regime_dataset(human);
    const std::string name = std::filesystem::path(dir).filename().string();
    if (kinds.empty()) continue;
    const auto t0 = std::chrono::steady_clock::now();
    auto prepared = targets::prepare_targets(target_config, dir, kinds);  // skips up-to-date files
    if (prepared.computed + prepared.stale > 0) record_stage(p, "prepare " + name, seconds_since(t0));
  }

  // 3. Train every arm (resuming an interrupted one), 4. evaluate on every split.
  const int64_t steps = p.config.get<int64_t>("train.steps", 1000);
  if (pixel_pretrain) ensure_pixel_pretrain(p, humans);
  std::vector<ArmResult> results;
  for (const auto& arm : arms) {
    ensure_run(p, arm.name, steps, [&] { return arm_config(p, arm); }, "arm " + arm.name + " (" + arm.label + ")");
    ArmResult r{arm, {}, nlohmann::json::object()};
    for (const auto& split : p.splits) {
      std::string out = p.eval(arm.name, split);
      std::string summary = fs::join(out, "summary.json");
      // Complete means evaluated on as many episodes as the preset asks for now.
      auto j = fs::exists(summary) ? nlohmann::json::parse(fs::read_text(summary), nullptr, false) : nlohmann::json();
      const int have = j.is_object() ? j.value("episodes", -1) : -1;
      if (have != p.eval_episodes) {
        if (fs::exists(summary))
          log_warn("study: eval ", arm.name, "/", split, " has ", have, " episodes, the preset asks for ",
                   p.eval_episodes, ": evaluating anew");
        EvalOptions o;
        o.task = p.task;
        o.split = split;
        o.episodes = p.eval_episodes;
        o.videos = p.eval_videos;
        o.image_size = p.image_size;
        o.max_duration_s = p.eval_max_duration_s;
        o.placement = p.placement;
        o.bound_seed = derive_seed(p.seed, arm.name + "/" + split);
        auto s = evaluate(train::latest_checkpoint(p.run(arm.name)), o, out);
        record_stage(p, "eval " + arm.name + "/" + split, s.seconds);
        log_info("study: ", arm.name, " ", format_summary(s));
        j = nlohmann::json::parse(fs::read_text(summary));
      } else {
        log_info("study: eval ", arm.name, "/", split, " complete, skipped");
      }
      r.split[split] = std::move(j);
    }
    r.analysis = analyse_arm(p, arm);
    results.push_back(r);
  }
  const double seconds = seconds_since(start);
  StudyResult result;
  result.dir = p.dir;
  result.report = write_report(p, results, seconds);
  result.seconds = seconds;
  return result;
}

}  // namespace egowam::eval
