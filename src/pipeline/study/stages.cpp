#include "pipeline/study/stages.h"

#include <filesystem>
#include <iomanip>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/data/action_chunk.h"
#include "egowam/data/relabel.h"
#include "egowam/eval/analysis.h"
#include "egowam/eval/rollout.h"
#include "egowam/io/dataset.h"
#include "egowam/sim/collect.h"
#include "egowam/train/run_dir.h"
#include "egowam/train/trainer.h"

namespace egowam::pipeline::study {
namespace {

bool run_complete(const Plan& p, const std::string& run, int64_t steps) { return train::latest_step(p.run(run)) >= steps; }

}  // namespace

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void record_stage(const Plan& p, const std::string& stage, double seconds) {
  const std::string path = fs::join(p.dir, "timings.json");
  nlohmann::json j = fs::exists(path) ? nlohmann::json::parse(fs::read_text(path)) : nlohmann::json::object();
  if (!j.contains("stages")) j["stages"] = nlohmann::json::array();
  j["stages"].push_back({{"stage", stage}, {"seconds", seconds}});
  fs::write_text_atomic(path, j.dump(2) + "\n");
}

void ensure_dataset(const Plan& p, const std::string& name, const std::string& embodiment, const std::string& style,
                    const std::string& scenes, int episodes, uint64_t seed) {
  std::string dir = p.dataset(name);
  if (fs::exists(fs::join(dir, "manifest.json"))) {
    const int64_t have = io::Dataset::open({dir}).size();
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

void ensure_relabel(const Plan& p) {
  const std::string dir = p.regime_dataset("relabel");
  const std::string settings = fs::join(dir, "collect.json");
  if (fs::exists(fs::join(dir, io::kManifestName)) && fs::exists(settings)) {
    const auto j = nlohmann::json::parse(fs::read_text(settings));
    if (io::Dataset::open({dir}).size() == p.robot_episodes && j.value("placement", 1.0) == p.placement) {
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
  }
  c.set("model.world.head", arm.head);
  c.set("targets.pixel.weights", p.encoder("vae"));
  c.set("targets.dino.weights", p.encoder("dino"));
  if (arm.pretrained_head) c.set("model.world.init_from", train::latest_checkpoint(p.run("pixel_pretrain")));
  return c;
}

void ensure_run(const Plan& p, const std::string& run, int64_t steps, const std::function<Config()>& make_config,
                const std::string& what) {
  const std::string dir = p.run(run);
  if (run_complete(p, run, steps)) {
    log_info("study: ", what, " trained, skipped");
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  if (fs::exists(fs::join(train::checkpoints_dir(dir), "latest"))) {
    train::resume(dir, {"train.stop_after=0"});
  } else {
    if (fs::exists(dir)) std::filesystem::remove_all(dir);  // started, no checkpoint
    log_info("study: training ", what);
    train::train(make_config(), dir);
  }
  record_stage(p, "train " + run, seconds_since(start));
}

void ensure_pixel_pretrain(const Plan& p, const std::set<std::string>& humans) {
  const int64_t steps = p.pixel_pretrain_steps;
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

nlohmann::json ensure_eval(const Plan& p, const StudyArm& arm, const std::string& split) {
  std::string out = p.eval(arm.name, split);
  std::string summary = fs::join(out, "summary.json");
  // Complete means evaluated on as many episodes as the preset asks for now.
  auto j = fs::exists(summary) ? nlohmann::json::parse(fs::read_text(summary), nullptr, false) : nlohmann::json();
  const int have = j.is_object() ? j.value("episodes", -1) : -1;
  if (have == p.eval_episodes) {
    log_info("study: eval ", arm.name, "/", split, " complete, skipped");
    return j;
  }
  if (fs::exists(summary))
    log_warn("study: eval ", arm.name, "/", split, " has ", have, " episodes, the preset asks for ", p.eval_episodes,
             ": evaluating anew");
  eval::EvalOptions o;
  o.task = p.task;
  o.split = split;
  o.episodes = p.eval_episodes;
  o.videos = p.eval_videos;
  o.image_size = p.image_size;
  o.max_duration_s = p.eval_max_duration_s;
  o.placement = p.placement;
  o.bound_seed = derive_seed(p.seed, arm.name + "/" + split);
  auto s = eval::evaluate(train::latest_checkpoint(p.run(arm.name)), o, out);
  record_stage(p, "eval " + arm.name + "/" + split, s.seconds);
  log_info("study: ", arm.name, " ", eval::format_summary(s));
  return nlohmann::json::parse(fs::read_text(summary));
}

nlohmann::json analyse_arm(const Plan& p, const StudyArm& arm) {
  const std::string path = fs::join(fs::join(p.dir, "analysis"), arm.name + ".json");
  if (fs::exists(path)) return nlohmann::json::parse(fs::read_text(path));
  const auto start = std::chrono::steady_clock::now();
  const std::string figures = fs::join(p.dir, "figures");
  fs::ensure_dir(figures);
  fs::ensure_dir(fs::join(p.dir, "analysis"));
  nlohmann::json j = nlohmann::json::object();
  if (!arm.human.empty()) {
    auto e = eval::embedding_projection(p.run(arm.name), p.embed_points,
                                  p.embed_k, fs::join(figures, "embed_" + arm.name + ".png"),
                                  p.seed);
    j["embedding"] = {{"points_per_embodiment", e.points_per_embodiment}, {"k", e.k},
                      {"other_fraction", e.other_fraction}, {"mixing", e.mixing},
                      {"centred_mixing", e.centred_mixing}, {"phase_gap", e.phase_gap},
                      {"explained", {e.explained[0], e.explained[1]}}, {"figure", "figures/embed_" + arm.name + ".png"}};
  }
  if (arm.head != "none") {
    double mse = eval::world_samples(p.run(arm.name), p.world_samples,
                               fs::join(figures, "world_" + arm.name + ".png"), p.seed);
    j["world"] = {{"mse", mse}, {"figure", "figures/world_" + arm.name + ".png"}};
    // The fraction of its target's variance the head explains on frames no arm trained on.
    std::map<std::string, std::vector<std::string>> heldout{{"robot", {p.dataset("heldout_robot")}}};
    if (!arm.human.empty() && arm.human != "relabel") heldout["human"] = {p.dataset("heldout_human_wild")};
    const auto fit = eval::world_fit(p.run(arm.name), heldout, p.heldout_samples, 4, p.seed);
    for (const auto& [embodiment, f] : fit)
      j["world"]["heldout"][embodiment] = {{"explained", f.explained}, {"mse", f.mse}, {"variance", f.variance},
                                           {"samples", f.samples}};
  }
  fs::write_text_atomic(path, j.dump(2) + "\n");
  record_stage(p, "analyse " + arm.name, seconds_since(start));
  return j;
}

}  // namespace egowam::pipeline::study
