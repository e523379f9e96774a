#include "egowam/pipeline/study.h"

#include <algorithm>
#include <filesystem>
#include <set>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/pipeline/pretrain.h"
#include "egowam/model/world_heads/registry.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"
#include "pipeline/study/report.h"
#include "pipeline/study/stages.h"

namespace egowam::pipeline {

std::vector<StudyArm> study_arms(const std::string& selection) {
  static const std::vector<std::string> core = {"bc_robot",        "bc_robot_s1",     "bc_relabel",
                                                "bc_wild",         "bc_wild_s1",      "wam_pixel_wild",
                                                "wam_dino_wild",   "wam_flow3d_wild", "bc_unaligned",
                                                "wam_flow3d_unaligned"};
  std::vector<StudyArm> out;
  if (selection == "all") return study::all_arms();
  std::vector<std::string> names;
  if (selection == "core") {
    names = core;
  } else {
    std::stringstream in(selection);
    for (std::string name; std::getline(in, name, ',');) names.push_back(name);
  }
  for (const auto& name : names) {
    auto it = std::find_if(study::all_arms().begin(), study::all_arms().end(), [&](const StudyArm& a) { return a.name == name; });
    if (it == study::all_arms().end()) {
      std::string known;
      for (const auto& a : study::all_arms()) known += " " + a.name;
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
  study::Plan p = study::make_plan(options);
  fs::ensure_dir(p.dir);
  p.config.save(fs::join(p.dir, "config.yaml"));
  // The cached target kind an arm trains on ("" for none, and for kinds the loader computes
  // from point tracks, like flow3d): the head's registry entry names it.
  auto cached_kind = [](const std::string& head) {
    const std::string& kind = model::world_head(head).target;
    return !kind.empty() && !targets::target_kind(kind).cache_array.empty() ? kind : std::string();
  };
  const bool pixel_pretrain = std::any_of(arms.begin(), arms.end(), [](const StudyArm& a) { return a.pretrained_head; });
  std::set<std::string> humans, kinds_used;
  for (const auto& a : arms) {
    if (!a.human.empty()) humans.insert(a.human);
    if (!cached_kind(a.head).empty()) kinds_used.insert(cached_kind(a.head));
  }
  if (pixel_pretrain) kinds_used.insert(cached_kind("pixel"));

  // 1. Data: robot lab demos; human regimes as the arms need them.
  ensure_dataset(p, "robot", "robot", "default", "lab", p.robot_episodes, derive_seed(p.seed, "study/robot") % 1000000);
  if (humans.count("indomain")) ensure_dataset(p, "human_indomain", "human", "default", "lab", p.indomain_episodes, derive_seed(p.seed, "study/indomain") % 1000000);
  if (humans.count("wild")) ensure_dataset(p, "human_wild", "human", "default", "wild", p.wild_episodes, derive_seed(p.seed, "study/wild") % 1000000);
  if (humans.count("unaligned")) ensure_dataset(p, "human_unaligned", "human", "unaligned", "wild", p.unaligned_episodes, derive_seed(p.seed, "study/unaligned") % 1000000);
  if (humans.count("relabel")) ensure_relabel(p);
  // Held-out frames for the world heads' explained variance (never trained on).
  const bool any_head = std::any_of(arms.begin(), arms.end(), [](const StudyArm& a) { return a.head != "none"; });
  const int heldout = p.heldout_episodes;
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
  if (kinds_used.count("pixel") && !study::encoder_current(p, "vae", "targets.pretrain_vae", datasets)) {
    auto report =
        timed(p, "pretrain vae", [&] { return pretrain_vae(encoder_config, datasets, p.encoder("vae")); });
    study::record_encoder(p, "vae", "targets.pretrain_vae", datasets);
    log_info("study: VAE loss ", report.first_loss(), " -> ", report.last_loss());
  }
  if (kinds_used.count("dino") && !study::encoder_current(p, "dino", "targets.pretrain_dino", datasets)) {
    auto report =
        timed(p, "pretrain dino", [&] { return pretrain_dino(encoder_config, datasets, p.encoder("dino")); });
    study::record_encoder(p, "dino", "targets.pretrain_dino", datasets);
    log_info("study: DINO loss ", report.first_loss(), " -> ", report.last_loss(),
             report.collapse().empty() ? "" : "; the teacher collapsed (" + report.collapse() + ")");
  }
  Config target_config = p.config;
  target_config.set("targets.pixel.weights", p.encoder("vae"));
  target_config.set("targets.dino.weights", p.encoder("dino"));
  // Encoder targets only where an arm trains on them: the robot's data with every head, a
  // human regime's with its arms' heads (the Pixel-PT pretraining reads pixel on all of them).
  auto needs = [&](const std::string& kind, const std::string& human) {
    if (kind == "pixel" && pixel_pretrain) return true;
    return std::any_of(arms.begin(), arms.end(), [&](const StudyArm& a) {
      return cached_kind(a.head) == kind && (human.empty() || a.human == human);
    });
  };
  std::vector<std::string> regimes{""};  // "" = the robot's data
  regimes.insert(regimes.end(), humans.begin(), humans.end());
  if (any_head) regimes.push_back("heldout");
  for (const auto& human : regimes) {
    std::vector<std::string> kinds;
    for (const auto& kind : kinds_used)
      if (human == "heldout" || needs(kind, human)) kinds.push_back(kind);
    if (human == "heldout") {
      for (const char* name : {"heldout_robot", "heldout_human_wild"}) {
        if (kinds.empty() || !fs::exists(fs::join(p.dataset(name), io::kManifestName))) continue;
        const auto t0 = std::chrono::steady_clock::now();
        auto prepared = targets::prepare_targets(target_config, p.dataset(name), kinds);
        if (prepared.computed + prepared.stale > 0) record_stage(p, std::string("prepare ") + name, study::seconds_since(t0));
      }
      continue;
    }
    const std::string dir = human.empty() ? p.dataset("robot") : p.regime_dataset(human);
    const std::string name = std::filesystem::path(dir).filename().string();
    if (kinds.empty()) continue;
    const auto t0 = std::chrono::steady_clock::now();
    auto prepared = targets::prepare_targets(target_config, dir, kinds);  // skips up-to-date files
    if (prepared.computed + prepared.stale > 0) record_stage(p, "prepare " + name, study::seconds_since(t0));
  }

  // 3. Train every arm (resuming an interrupted one), 4. evaluate on every split.
  const int64_t steps = p.train_steps;
  if (pixel_pretrain) ensure_pixel_pretrain(p, humans);
  std::vector<study::ArmResult> results;
  for (const auto& arm : arms) {
    ensure_run(p, arm.name, steps, [&] { return arm_config(p, arm); }, "arm " + arm.name + " (" + arm.label + ")");
    study::ArmResult r;
    r.arm = arm;
    for (const auto& split : p.splits) r.split[split] = ensure_eval(p, arm, split);
    r.analysis = analyse_arm(p, arm);
    results.push_back(r);
  }
  const double seconds = study::seconds_since(start);
  StudyResult result;
  result.dir = p.dir;
  result.report = write_report(p, results, seconds);
  result.seconds = seconds;
  return result;
}

}  // namespace egowam::pipeline
