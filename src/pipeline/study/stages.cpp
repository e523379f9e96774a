#include "pipeline/study/stages.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <optional>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/relabel.h"
#include "egowam/analysis/analysis.h"
#include "egowam/eval/rollout.h"
#include "egowam/io/dataset.h"
#include "egowam/sim/collect.h"
#include "egowam/sim/simulation.h"
#include "egowam/run/provenance.h"
#include "egowam/run/run_dir.h"
#include "egowam/train/trainer.h"

namespace egowam::pipeline::study {
namespace {

bool run_complete(const Plan& p, const std::string& run, int64_t steps) { return run::latest_step(p.run(run)) >= steps; }

// What a collection was asked for, in collect.json's keys.
nlohmann::json collect_request(const sim::CollectOptions& o) {
  return {{"task", o.task},   {"embodiment", o.embodiment}, {"style", o.style},
          {"scenes", o.scenes}, {"seed", o.seed},           {"image_size", o.record.image_size},
          {"wrist", o.record.wrist}, {"track_points", o.record.tracks.num_points}, {"placement", o.placement}};
}

sim::CollectOptions collect_options(const Plan& p, const std::string& dir, const std::string& embodiment,
                                    const std::string& style, const std::string& scenes, int episodes, uint64_t seed) {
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
  o.placement = embodiment == "human" ? p.human_placement : p.placement;
  return o;
}

// How a dataset folder differs from what `want` asks for: its episode count and every
// recorded collect setting. Empty: complete and collected under these settings.
std::vector<std::string> dataset_changes(const std::string& dir, const nlohmann::json& want, int episodes) {
  if (!fs::exists(fs::join(dir, io::kManifestName))) return {"no manifest"};
  std::vector<std::string> changes;
  const int64_t have = io::Dataset::open({dir}).size();
  if (have != episodes) changes.push_back("episodes: " + std::to_string(have) + " -> " + std::to_string(episodes));
  const std::string settings = fs::join(dir, "collect.json");
  auto recorded = fs::exists(settings) ? nlohmann::json::parse(fs::read_text(settings), nullptr, false) : nlohmann::json();
  if (!recorded.is_object()) return {"no collect.json"};
  for (const auto& [key, value] : want.items()) {
    const std::string had = recorded.contains(key) ? recorded[key].dump() : "(none)";
    if (had != value.dump()) changes.push_back(key + ": " + had + " -> " + value.dump());
  }
  return changes;
}

nlohmann::json encoder_record(const Plan& p, const std::string& section, const std::vector<std::string>& datasets) {
  nlohmann::json data = nlohmann::json::array();
  for (const auto& d : datasets) data.push_back({{"dir", d}, {"fingerprint", run::dataset_fingerprint(d)}});
  return {{"config", p.config.sub(section).dump()},
          {"seed", p.config.get<uint64_t>("seed", 0)},
          {"datasets", data}};
}

std::string encoder_record_path(const Plan& p, const std::string& name) {
  return fs::join(fs::join(p.dir, "encoders"), name + ".provenance.json");
}

// How a run folder differs from what the study would train now: its resolved config (the
// resume-only train.stop_after aside), its datasets and encoders.
std::vector<std::string> run_changes(const std::string& dir, const Config& want) {
  const nlohmann::json recorded = run::read_run_provenance(dir);
  if (recorded.is_null()) return {"no provenance.json (trained before runs recorded it)"};
  // Sections nothing in training reads (the study's own keys, the demo, the importers).
  // train.val only measures: a run trained without it is the same run.
  auto changes = run::config_differences(Config::load(fs::join(dir, "config.yaml")), want,
                                           {"train.stop_after", "train.val", "study", "demo", "import"});
  const nlohmann::json now = run::run_provenance(want);
  for (const char* part : {"datasets", "encoders"}) {
    auto more = run::json_differences(recorded.value(part, nlohmann::json()), now[part], part);
    changes.insert(changes.end(), more.begin(), more.end());
  }
  return changes;
}

}  // namespace

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void record_stage(const Plan& p, const std::string& stage, double seconds) {
  const std::string path = fs::join(p.dir, "timings.json");
  // Stage processes running side by side append to the same file: one at a time.
  const std::string lock_path = path + ".lock";
  const int lock = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  check(lock >= 0, lock_path, ": cannot open: ", std::strerror(errno));
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }  // closing releases the lock
  } unlock{lock};
  while (::flock(lock, LOCK_EX) != 0) check(errno == EINTR, lock_path, ": cannot lock: ", std::strerror(errno));
  nlohmann::json j = fs::exists(path) ? nlohmann::json::parse(fs::read_text(path)) : nlohmann::json::object();
  if (!j.contains("stages")) j["stages"] = nlohmann::json::array();
  j["stages"].push_back({{"stage", stage}, {"seconds", seconds}});
  fs::write_text_atomic(path, j.dump(2) + "\n");
}

void ensure_dataset(const Plan& p, const std::string& name, const std::string& embodiment, const std::string& style,
                    const std::string& scenes, int episodes, uint64_t seed) {
  std::string dir = p.dataset(name);
  const sim::CollectOptions o = collect_options(p, dir, embodiment, style, scenes, episodes, seed);
  if (fs::exists(fs::join(dir, io::kManifestName))) {
    const auto changes = dataset_changes(dir, collect_request(o), episodes);
    if (changes.empty()) {
      log_info("study: dataset ", name, " complete, skipped");
      return;
    }
    log_warn("study: dataset ", name, " was collected under other settings (", run::join_differences(changes),
             "): collecting anew");
  }
  auto summary = sim::collect(o);
  record_stage(p, "collect " + name, summary.seconds);
  log_info("study: dataset ", name, ": ", summary.successes, " episodes, ", summary.failures, " failed demos dropped, ",
           std::setprecision(3), summary.seconds_per_episode(), " s/episode");
}

void ensure_relabel(const Plan& p) {
  const std::string dir = p.regime_dataset("relabel");
  const std::string settings = fs::join(dir, "collect.json");
  const uint64_t seed = derive_seed(p.seed, "study/relabel") % 1000000;
  // The copy carries robot_other's collect.json: the settings it was collected under.
  const auto want = collect_request(collect_options(p, p.dataset("robot_other"), "robot", "default", "lab",
                                                    p.robot_episodes, seed));
  if (dataset_changes(dir, want, p.robot_episodes).empty()) {
    log_info("study: dataset robot_relabel complete, skipped");
    return;
  }
  ensure_dataset(p, "robot_other", "robot", "default", "lab", p.robot_episodes, seed);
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

bool encoder_current(const Plan& p, const std::string& name, const std::string& section,
                     const std::vector<std::string>& datasets) {
  if (!fs::exists(p.encoder(name))) return false;
  const std::string path = encoder_record_path(p, name);
  auto recorded = fs::exists(path) ? nlohmann::json::parse(fs::read_text(path), nullptr, false) : nlohmann::json();
  if (recorded.is_object()) recorded.erase("code_version");  // recorded, not a reason to retrain
  const auto changes = run::json_differences(recorded, encoder_record(p, section, datasets));
  if (changes.empty()) return true;
  log_warn("study: encoder ", name, " was pretrained under other settings (", run::join_differences(changes),
           "): pretraining anew");
  return false;
}

void record_encoder(const Plan& p, const std::string& name, const std::string& section,
                    const std::vector<std::string>& datasets) {
  nlohmann::json record = encoder_record(p, section, datasets);
  record["code_version"] = run::code_version();
  fs::write_text_atomic(encoder_record_path(p, name), record.dump(2) + "\n");
}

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
    c.set("data.horizon_s.relabel", data::ChunkSpec::from_config(c, "robot").horizon_s);
    c.set("train.batch.relabel", p.human_batch);
  } else if (!arm.human.empty()) {
    c.set("train.data.human", p.regime_dataset(arm.human));
  } else {
    // Robot-only: the model gets only the robot's stems.
    YAML::Node robot_only(YAML::NodeType::Map);
    robot_only["robot"] = YAML::Clone(p.config.root()["model"]["embodiments"]["robot"]);
    c.set_node("model.embodiments", robot_only);
    // The control for batch size: as many samples a step as a co-trained arm, all robot.
    if (arm.cotrain_batch) c.set("train.batch.robot", p.robot_batch + p.human_batch);
  }
  // The world channel alone: human frames train the world head, their actions nothing.
  if (arm.human_action_weight != 1.0) c.set("model.embodiments.human.action_loss_weight", arm.human_action_weight);
  c.set("model.world.head", arm.head);
  // Held-out validation losses (frames no arm trains on); they change nothing in training.
  c.set("train.val.data.robot", p.dataset("heldout_robot"));
  if (!arm.human.empty() && arm.human != "relabel") c.set("train.val.data.human", p.dataset("heldout_human_wild"));
  // Only the encoder the arm's targets come from: a run records the fingerprints of the
  // encoders its config names, and a BC arm trained before the encoders exist (beside their
  // pretraining) must not look stale once they do.
  set_encoder_weights(c, p, arm.head);
  if (arm.pretrained_head) c.set("model.world.init_from", run::latest_checkpoint(p.run(p.head_pretrain_run(arm.head))));
  return c;
}

// A training of this plan runs as srun tasks: more than one asked for, and inside a SLURM job.
static bool under_srun(const Plan& p) { return p.slurm.tasks > 1 && std::getenv("SLURM_JOB_ID") != nullptr; }

bool run_current(const Plan& p, const std::string& run, int64_t steps, const Config& want) {
  const std::string dir = p.run(run);
  return fs::exists(fs::join(dir, "config.yaml")) && run_complete(p, run, steps) && run_changes(dir, want).empty();
}

void ensure_run(const Plan& p, const std::string& run, int64_t steps, const std::function<Config()>& make_config,
                const std::string& what) {
  const std::string dir = p.run(run);
  std::optional<Config> config;  // made once, where it is needed
  auto made = [&]() -> const Config& {
    if (!config) config = make_config();
    return *config;
  };
  if (fs::exists(fs::join(dir, "config.yaml"))) {
    const auto changes = run_changes(dir, made());
    if (!changes.empty()) {
      log_warn("study: ", what, " in ", dir, " was trained under other settings (", run::join_differences(changes),
               "): training anew");
      std::filesystem::remove_all(dir);
    }
  }
  if (run_complete(p, run, steps)) {
    log_info("study: ", what, " trained, skipped");
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  if (fs::exists(fs::join(run::checkpoints_dir(dir), "latest"))) {
    if (under_srun(p)) study::train_under_srun(dir, p.slurm, nullptr);
    else train::resume(dir, {"train.stop_after=0"});
  } else {
    if (fs::exists(dir)) std::filesystem::remove_all(dir);  // started, no checkpoint
    log_info("study: training ", what);
    if (under_srun(p)) study::train_under_srun(dir, p.slurm, &made());
    else train::train(made(), dir);
  }
  record_stage(p, "train " + run, seconds_since(start));
}

void ensure_head_pretrain(const Plan& p, const std::string& head, const std::set<std::string>& humans) {
  const int64_t steps = p.head_pretrain_steps;
  ensure_run(p, p.head_pretrain_run(head), steps, [&] {
    Config c = p.config;
    c.set("train.data.robot", p.dataset("robot"));
    YAML::Node human_dirs(YAML::NodeType::Sequence);
    for (const auto& h : humans)
      if (h != "relabel") human_dirs.push_back(p.regime_dataset(h));
    if (human_dirs.size() > 0) c.set_node("train.data.human", human_dirs);
    c.set("train.steps", steps);
    c.set("model.world.head", head);
    c.set("model.action_weight", 0.0);
    set_encoder_weights(c, p, head);
    return c;
  }, "the " + head + " head's video-prediction pretraining");
}

namespace {

eval::EvalOptions eval_options(const Plan& p, const StudyArm& arm, const std::string& split, bool blind) {
  eval::EvalOptions o;
  o.task = p.task;
  o.split = split;
  o.episodes = p.eval_episodes;
  o.videos = p.eval_videos;
  o.image_size = p.image_size;
  o.max_duration_s = p.eval_max_duration_s;
  o.placement = p.split_placement(split);
  o.blind = blind;
  // Training seed k evaluates its own block of the split's episode seeds, the same block for
  // every arm: the per-seed paired differences are then independent samples of the split (the
  // paired t over seeds holds the episode sampling too), not all of one fixed set. Seed 0 keeps
  // the split's fixed list.
  if (arm.train_seed > 0)
    o.first_seed = static_cast<int64_t>(sim::split_seeds(split, 1).front()) +
                   static_cast<int64_t>(arm.train_seed) * p.eval_episodes;
  o.bound_seed = derive_seed(p.seed, arm.name + "/" + split + (blind ? "/blind" : ""));
  // 0: every core (the rollouts are single-threaded simulation plus batch-1 inference); a
  // stage process running beside others gets its share. Results do not depend on it.
  o.workers = p.eval_workers;
  return o;
}

// How eval/<arm>_<split>/summary.json differs from an evaluation of the checkpoint there now
// with the plan's options; {"no summary"} when there is none, empty when it is complete.
std::vector<std::string> eval_changes(const Plan& p, const StudyArm& arm, const std::string& split, bool blind,
                                      nlohmann::json* summary_out = nullptr) {
  const std::string summary = fs::join(p.eval(arm.name, split, blind), "summary.json");
  if (!fs::exists(summary)) return {"no summary"};
  auto j = nlohmann::json::parse(fs::read_text(summary), nullptr, false);
  const std::string checkpoint = run::latest_checkpoint(p.run(arm.name));
  const nlohmann::json want = {{"checkpoint_fingerprint", eval::checkpoint_fingerprint(checkpoint)},
                               {"options", eval::options_record(eval_options(p, arm, split, blind))}};
  nlohmann::json had = nlohmann::json::object();
  if (j.is_object())
    for (const char* key : {"checkpoint_fingerprint", "options"}) had[key] = j.value(key, nlohmann::json());
  if (summary_out) *summary_out = j;
  return run::json_differences(had, want);
}

}  // namespace

bool eval_current(const Plan& p, const StudyArm& arm, const std::string& split, bool blind) {
  return fs::exists(fs::join(run::checkpoints_dir(p.run(arm.name)), "latest")) &&
         eval_changes(p, arm, split, blind).empty();
}

nlohmann::json ensure_eval(const Plan& p, const StudyArm& arm, const std::string& split, bool blind) {
  const std::string out = p.eval(arm.name, split, blind);
  const eval::EvalOptions o = eval_options(p, arm, split, blind);
  const std::string stage = arm.name + "/" + split + (blind ? "/blind" : "");
  // Complete means evaluated with these options on the checkpoint there now.
  nlohmann::json had;
  const auto changes = eval_changes(p, arm, split, blind, &had);
  if (changes.empty()) {
    log_info("study: eval ", stage, " complete, skipped");
    return had;
  }
  if (changes.front() != "no summary")
    log_warn("study: eval ", stage, " was made under other settings (", run::join_differences(changes),
             "): evaluating anew");
  auto s = eval::evaluate(run::latest_checkpoint(p.run(arm.name)), o, out);
  record_stage(p, "eval " + stage, s.seconds);
  log_info("study: ", arm.name, " ", eval::format_summary(s));
  return nlohmann::json::parse(fs::read_text(fs::join(out, "summary.json")));
}

nlohmann::json analyse_arm(const Plan& p, const StudyArm& arm) {
  const std::string path = fs::join(fs::join(p.dir, "analysis"), arm.name + ".json");
  const std::string fingerprint = eval::checkpoint_fingerprint(run::latest_checkpoint(p.run(arm.name)));
  // Version 2: the world heads' shuffled-token gap; 3: flow3d's explained variance by part.
  constexpr int kAnalysisVersion = 4;  // 4: a part with a trace of variance is "no motion"; points per kind's dims
  if (fs::exists(path)) {
    auto j = nlohmann::json::parse(fs::read_text(path), nullptr, false);
    const bool same_checkpoint = j.is_object() && j.value("checkpoint_fingerprint", "") == fingerprint;
    if (same_checkpoint && j.value("analysis_version", 1) == kAnalysisVersion) return j;
    log_warn("study: analysis of ", arm.name, same_checkpoint ? " is of an earlier analysis version" : " is of another checkpoint",
             ": analysing anew");
  }
  const auto start = std::chrono::steady_clock::now();
  const std::string figures = fs::join(p.dir, "figures");
  fs::ensure_dir(figures);
  fs::ensure_dir(fs::join(p.dir, "analysis"));
  nlohmann::json j = nlohmann::json::object();
  if (!arm.human.empty()) {
    auto e = analysis::embedding_projection(p.run(arm.name), p.embed_points,
                                  p.embed_k, fs::join(figures, "embed_" + arm.name + ".png"),
                                  p.seed);
    j["embedding"] = {{"points_per_embodiment", e.points_per_embodiment}, {"k", e.k},
                      {"other_fraction", e.other_fraction}, {"mixing", e.mixing},
                      {"centred_mixing", e.centred_mixing}, {"phase_gap", e.phase_gap},
                      {"explained", {e.explained[0], e.explained[1]}}, {"figure", "figures/embed_" + arm.name + ".png"}};
  }
  if (arm.head != "none") {
    double mse = analysis::world_samples(p.run(arm.name), p.world_samples,
                               fs::join(figures, "world_" + arm.name + ".png"), p.seed);
    j["world"] = {{"mse", mse}, {"figure", "figures/world_" + arm.name + ".png"}};
    // The fraction of its target's variance the head explains on frames no arm trained on.
    std::map<std::string, std::vector<std::string>> heldout{{"robot", {p.dataset("heldout_robot")}}};
    if (!arm.human.empty() && arm.human != "relabel") heldout["human"] = {p.dataset("heldout_human_wild")};
    const auto fit = analysis::world_fit(p.run(arm.name), heldout, p.heldout_samples, 4, p.seed);
    for (const auto& [embodiment, f] : fit) {
      j["world"]["heldout"][embodiment] = {{"explained", f.explained},
                                           {"mse", f.mse},
                                           {"variance", f.variance},
                                           {"samples", f.samples},
                                           {"mse_shuffled", f.mse_shuffled},
                                           {"gap", f.gap},
                                           {"gap_ci95", {f.gap_lower, f.gap_upper}}};
      for (const auto& [part, explained] : f.part_explained)
        j["world"]["heldout"][embodiment]["parts"][part] = {
            {"explained", std::isfinite(explained) ? nlohmann::json(explained) : nlohmann::json()},
            {"mse", f.part_mse.at(part)},
            {"points", f.part_elements.at(part)}};
    }
  }
  j["checkpoint_fingerprint"] = fingerprint;
  j["analysis_version"] = kAnalysisVersion;
  fs::write_text_atomic(path, j.dump(2) + "\n");
  record_stage(p, "analyse " + arm.name, seconds_since(start));
  return j;
}

}  // namespace egowam::pipeline::study
