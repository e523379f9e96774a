#include "egowam/pipeline/study.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/io/dataset.h"
#include "egowam/pipeline/pretrain.h"
#include "egowam/targets/cache.h"
#include "pipeline/study/jobs.h"
#include "pipeline/study/report.h"
#include "pipeline/study/stages.h"

namespace egowam::pipeline {

std::vector<StudyArm> study_arms(const std::string& selection) {
  static const std::map<std::string, std::vector<std::string>> named = {
      {"core",
       {"bc_robot", "bc_wild", "wam_flow3d_wild", "bc_robot_cobatch", "wam_flow3d_robot", "wam_flow3d_wild_world",
        "bc_relabel"}},
      {"heads",
       {"bc_robot", "bc_wild", "wam_flow3d_wild", "bc_robot_cobatch", "wam_flow3d_robot", "wam_flow3d_wild_world",
        "bc_relabel", "wam_pixel_wild", "wam_dino_wild", "wam_pixel_robot", "wam_dino_robot"}},
      {"ablation", {"bc_robot", "bc_wild", "bc_unaligned", "wam_flow3d_unaligned"}},
  };
  if (selection == "all") return study::all_arms();
  std::vector<std::string> names;
  if (named.count(selection)) {
    names = named.at(selection);
  } else {
    std::stringstream in(selection);
    for (std::string name; std::getline(in, name, ',');) names.push_back(name);
  }
  std::vector<StudyArm> out;
  for (const auto& name : names) {
    auto it = std::find_if(study::all_arms().begin(), study::all_arms().end(), [&](const StudyArm& a) { return a.name == name; });
    if (it == study::all_arms().end()) {
      std::string known;
      for (const auto& a : study::all_arms()) known += " " + a.name;
      fail("study: unknown arm '", name, "'; arms: core, heads, ablation, all,", known,
           " (training seeds come from study.seeds, not from arm names)");
    }
    if (std::none_of(out.begin(), out.end(), [&](const StudyArm& a) { return a.name == name; })) out.push_back(*it);
  }
  check(!out.empty(), "study: --arms selects no arm");
  return out;
}

std::vector<StudyArm> seed_instances(const std::vector<StudyArm>& arms, int seeds, int control_seeds) {
  std::vector<StudyArm> out;
  for (const auto& arm : arms) {
    const int n = arm.control ? control_seeds : seeds;
    for (int k = 0; k < n; ++k) {
      StudyArm instance = arm;
      instance.train_seed = k;
      if (k > 0) {
        instance.name = arm.name + "_s" + std::to_string(k);
        instance.label = arm.label + ", seed " + std::to_string(k);
        instance.repeats = arm.name;
      }
      out.push_back(instance);
    }
  }
  return out;
}

std::vector<StudyComparison> study_comparisons(const std::vector<StudyArm>& arms) {
  // a, b, the one factor they differ in, the paper's predicted sign (0: no claim) and claim.
  static const std::vector<StudyComparison> all = {
      {"wam_flow3d_wild", "bc_wild", "world head (3D flow, with its future tokens)", +1,
       "WAM-3D-Flow co-trained with wild human data beats BC co-trained with it"},
      {"wam_dino_wild", "bc_wild", "world head (DINO, with its future tokens)", +1,
       "WAM-DINO co-trained with wild human data beats BC co-trained with it"},
      {"wam_pixel_wild", "bc_wild", "world head (pixel VAE latents, with its future tokens)", 0, ""},
      {"wam_pixelpt_wild", "wam_pixel_wild", "the pixel head's video-prediction pretraining", 0, ""},
      {"wam_flow3d_wild", "wam_flow3d_robot", "wild human data added to the 3D-flow WAM", +1,
       "wild human data helps a WAM (3D flow) over the same WAM on robot data alone"},
      {"wam_dino_wild", "wam_dino_robot", "wild human data added to the DINO WAM", 0, ""},
      {"wam_pixel_wild", "wam_pixel_robot", "wild human data added to the pixel WAM", 0, ""},
      {"wam_flow3d_wild_world", "wam_flow3d_robot", "wild human data through the world head only (human action weight 0)",
       +1, "the world channel alone carries transfer from wild human data"},
      {"wam_flow3d_wild", "wam_flow3d_wild_world", "the human's action loss (weight 1 vs 0)", 0, ""},
      {"bc_wild", "bc_robot_cobatch", "the human batch's share of each step's samples from wild humans, not the robot",
       0, ""},
      {"bc_wild", "bc_robot", "wild human data added to BC (a human batch beside the robot's)", 0, ""},
      {"bc_robot_cobatch", "bc_robot", "robot batch = the co-trained arms' robot + human batch", 0, ""},
      {"wam_flow3d_robot", "bc_robot", "world head (3D flow) on robot data alone", 0, ""},
      {"wam_dino_robot", "bc_robot", "world head (DINO) on robot data alone", 0, ""},
      {"wam_pixel_robot", "bc_robot", "world head (pixel) on robot data alone", 0, ""},
      {"bc_relabel", "bc_robot", "as many more robot demos, as a 2nd embodiment (aligned-data ceiling)", 0, ""},
      {"bc_unaligned", "bc_robot", "unaligned human data added to BC", -1,
       "unaligned human data drags BC below robot-only BC"},
      {"bc_unaligned", "bc_wild", "unaligned instead of aligned human behaviour", 0, ""},
      {"wam_flow3d_unaligned", "bc_unaligned", "world head (3D flow) with unaligned human data", +1,
       "a WAM (3D flow) withstands unaligned human data better than BC"},
      {"bc_steady", "bc_wild", "the wearer's head kept on the task", 0, ""},
      {"bc_indomain", "bc_robot", "in-domain human data added to BC", 0, ""},
      {"wam_flow3d_indomain", "bc_indomain", "world head (3D flow) with in-domain human data", 0, ""},
      {"wam_dino_indomain", "bc_indomain", "world head (DINO) with in-domain human data", 0, ""},
      {"wam_pixel_indomain", "bc_indomain", "world head (pixel) with in-domain human data", 0, ""},
  };
  auto has = [&](const std::string& name) {
    return std::any_of(arms.begin(), arms.end(), [&](const StudyArm& a) { return a.name == name; });
  };
  std::vector<StudyComparison> out;
  for (const auto& c : all)
    if (has(c.a) && has(c.b)) out.push_back(c);
  return out;
}

namespace {

// What every stage of one study needs: the plan, the arms (one instance per training seed) and
// what they share.
struct Context {
  study::Plan p;
  std::vector<StudyArm> bases;  // the arms as selected (seed 0 of each)
  std::vector<StudyArm> arms;   // every arm x training seed
  std::set<std::string> blind;  // instances also evaluated with black images
  std::set<std::string> humans;
  std::map<std::string, std::set<std::string>> target_needs;  // study::target_needs(arms)
  std::set<std::string> kinds_used;  // every kind any dataset needs: the robot's data needs them all
  bool pixel_pretrain = false, any_head = false, pilot = false;
};

using study::cached_kind;

Context make_context(const StudyOptions& options) {
  Context c;
  c.p = study::make_plan(options);
  c.pilot = options.pilot;
  if (options.pilot) {
    // The primary comparison's arms on the pilot's seeds, on calibration episodes only: the
    // same runs the study trains (same configs), evaluated where no split looks.
    c.bases = study_arms(c.p.primary_a + "," + c.p.primary_b);
    c.p.seeds = c.p.control_seeds = c.p.pilot_seeds;
    c.p.splits = {"calib"};
    c.p.eval_episodes = c.p.pilot_episodes;
    c.p.blind_arms.clear();
  } else {
    c.bases = study_arms(options.arms);
  }
  c.arms = seed_instances(c.bases, c.p.seeds, c.p.control_seeds);
  for (const auto& a : c.arms) {
    const std::string base = a.repeats.empty() ? a.name : a.repeats;
    if (a.train_seed < c.p.blind_seeds && std::count(c.p.blind_arms.begin(), c.p.blind_arms.end(), base))
      c.blind.insert(a.name);
  }
  c.pixel_pretrain = std::any_of(c.arms.begin(), c.arms.end(), [](const StudyArm& a) { return a.pretrained_head; });
  for (const auto& a : c.arms)
    if (!a.human.empty()) c.humans.insert(a.human);
  c.target_needs = study::target_needs(c.arms);
  if (c.target_needs.count("")) c.kinds_used = c.target_needs.at("");
  c.any_head = std::any_of(c.arms.begin(), c.arms.end(), [](const StudyArm& a) { return a.head != "none"; });
  return c;
}

// 1. Data: robot lab demos; human regimes as the arms need them.
void collect_data(const Context& c) {
  const study::Plan& p = c.p;
  const auto& humans = c.humans;
  ensure_dataset(p, "robot", "robot", "default", "lab", p.robot_episodes, derive_seed(p.seed, "study/robot") % 1000000);
  if (humans.count("indomain")) ensure_dataset(p, "human_indomain", "human", "default", "lab", p.indomain_episodes, derive_seed(p.seed, "study/indomain") % 1000000);
  if (humans.count("wild")) ensure_dataset(p, "human_wild", "human", "default", "wild", p.wild_episodes, derive_seed(p.seed, "study/wild") % 1000000);
  if (humans.count("unaligned")) ensure_dataset(p, "human_unaligned", "human", "unaligned", "wild", p.unaligned_episodes, derive_seed(p.seed, "study/unaligned") % 1000000);
  // The wild episodes again (same seed: same scenes, hands and grippers) with the head kept on the
  // task: what the wearer's glances cost.
  if (humans.count("steady")) ensure_dataset(p, "human_steady", "human", "steady", "wild", p.wild_episodes, derive_seed(p.seed, "study/wild") % 1000000);
  if (humans.count("relabel")) ensure_relabel(p);
  // Held-out frames (never trained on): every arm's validation loss, the world heads'
  // explained variance.
  const int heldout = p.heldout_episodes;
  ensure_dataset(p, "heldout_robot", "robot", "default", "lab", heldout, derive_seed(p.seed, "study/heldout_robot") % 1000000);
  if (humans.count("wild") || humans.count("unaligned") || humans.count("indomain") || humans.count("steady"))
    ensure_dataset(p, "heldout_human_wild", "human", "default", "wild", heldout,
                   derive_seed(p.seed, "study/heldout_human") % 1000000);
}

// Whether an arm trains on targets the encoders make (it waits for prepare_world).
bool needs_encoders(const StudyArm& arm) { return arm.pretrained_head || !cached_kind(arm.head).empty(); }

// 2. Encoders (trained on all frames of the study's data) and their target caches.
void prepare_world(const Context& c) {
  const study::Plan& p = c.p;
  const auto& humans = c.humans;
  const auto& kinds_used = c.kinds_used;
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
  // Encoder targets only where an arm trains on them, and on the held-out frames every kind.
  const auto& needs = c.target_needs;
  std::vector<std::string> regimes{""};  // "" = the robot's data
  regimes.insert(regimes.end(), humans.begin(), humans.end());
  if (c.any_head) regimes.push_back("heldout");
  for (const auto& human : regimes) {
    if (human == "heldout") {
      const std::vector<std::string> kinds(kinds_used.begin(), kinds_used.end());
      for (const char* name : {"heldout_robot", "heldout_human_wild"}) {
        if (kinds.empty() || !fs::exists(fs::join(p.dataset(name), io::kManifestName))) continue;
        const auto t0 = std::chrono::steady_clock::now();
        auto prepared = targets::prepare_targets(target_config, p.dataset(name), kinds);
        if (prepared.computed + prepared.stale > 0) record_stage(p, std::string("prepare ") + name, study::seconds_since(t0));
      }
      continue;
    }
    if (!needs.count(human)) continue;
    const std::vector<std::string> kinds(needs.at(human).begin(), needs.at(human).end());
    const std::string dir = human.empty() ? p.dataset("robot") : p.regime_dataset(human);
    const std::string name = std::filesystem::path(dir).filename().string();
    const auto t0 = std::chrono::steady_clock::now();
    auto prepared = targets::prepare_targets(target_config, dir, kinds);  // skips up-to-date files
    if (prepared.computed + prepared.stale > 0) record_stage(p, "prepare " + name, study::seconds_since(t0));
  }
}

const std::string kPixelPretrainRun = "pixel_pretrain";

void train_arm(const Context& c, const StudyArm& arm) {
  ensure_run(c.p, arm.name, c.p.train_steps, [&] { return arm_config(c.p, arm); }, "arm " + arm.name + " (" + arm.label + ")");
}

const StudyArm& find_arm(const Context& c, const std::string& name, const std::string& stage) {
  for (const auto& a : c.arms)
    if (a.name == name) return a;
  fail("study --stage '", stage, "': arm '", name, "' is not among --arms ", "(", c.arms.size(), " arms)");
}

// One stage in this process: "prepare", "train <arm>", "train pixel_pretrain", "eval <arm>/<split>",
// "eval <arm>/<split>/blind".
void run_stage(const Context& c, const std::string& stage) {
  const size_t space = stage.find(' ');
  const std::string verb = stage.substr(0, space);
  const std::string what = space == std::string::npos ? "" : stage.substr(space + 1);
  if (verb == "prepare" && what.empty()) {
    prepare_world(c);
  } else if (verb == "train" && what == kPixelPretrainRun) {
    ensure_pixel_pretrain(c.p, c.humans);
  } else if (verb == "train" && !what.empty()) {
    train_arm(c, find_arm(c, what, stage));
  } else if (verb == "eval" && what.find('/') != std::string::npos) {
    std::string split = what.substr(what.find('/') + 1);
    const bool blind = split.size() > 6 && split.compare(split.size() - 6, 6, "/blind") == 0;
    if (blind) split.resize(split.size() - 6);
    check(std::find(c.p.splits.begin(), c.p.splits.end(), split) != c.p.splits.end(), "study --stage '", stage,
          "': split '", split, "' is not among study.splits");
    const StudyArm& arm = find_arm(c, what.substr(0, what.find('/')), stage);
    check(!blind || c.blind.count(arm.name), "study --stage '", stage, "': arm '", arm.name,
          "' is not evaluated blind (study.blind_arms, study.blind_seeds)");
    ensure_eval(c.p, arm, split, blind);
  } else {
    fail("study --stage '", stage, "': not a stage (prepare | train <arm> | eval <arm>/<split>[/blind])");
  }
}

// The stages after data collection as jobs for study::run_jobs: each waits for the stages it
// reads, and only the ones not already complete are listed.
std::vector<study::Job> pending_jobs(const Context& c) {
  const study::Plan& p = c.p;
  std::vector<study::Job> jobs;
  const bool encoders = !c.kinds_used.empty();
  if (encoders) jobs.push_back({"prepare", {}, 0});
  if (c.pixel_pretrain) jobs.push_back({"train " + kPixelPretrainRun, {"prepare"}, 1});  // checks itself
  auto listed = [&](const std::string& name) {
    return std::any_of(jobs.begin(), jobs.end(), [&](const study::Job& j) { return j.name == name; });
  };
  for (const auto& arm : c.arms) {
    const std::string train = "train " + arm.name;
    // Longer runs first: co-training adds a second batch, a world head its loss.
    const int cost = 1 + (arm.human.empty() ? 0 : 1) + (arm.head == "none" ? 0 : 1);
    std::vector<std::string> after;
    if (needs_encoders(arm) && encoders) after.push_back("prepare");
    if (arm.pretrained_head) after.push_back("train " + kPixelPretrainRun);
    // A run's record names its encoders: checkable once they exist (were they pretrained anew
    // by the prepare stage, finish() retrains the arm in this process).
    const std::string kind = cached_kind(arm.head);
    const bool checkable = !arm.pretrained_head && (kind.empty() || fs::exists(p.target_encoder(kind)));
    const bool current = checkable && run_current(p, arm.name, p.train_steps, arm_config(p, arm));
    if (!current) jobs.push_back({train, after, 10 - cost});
    for (const auto& split : p.splits) {
      for (const bool blind : {false, true}) {
        if (blind && !c.blind.count(arm.name)) continue;
        if (current && eval_current(p, arm, split, blind)) continue;
        jobs.push_back({"eval " + arm.name + "/" + split + (blind ? "/blind" : ""),
                        listed(train) ? std::vector<std::string>{train} : after, 20});
      }
    }
  }
  return jobs;
}

StudyResult finish(const Context& c, std::chrono::steady_clock::time_point start) {
  std::vector<study::ArmResult> results;
  for (const auto& arm : c.arms) {
    train_arm(c, arm);  // complete: skipped
    study::ArmResult r;
    r.arm = arm;
    for (const auto& split : c.p.splits) {
      r.split[split] = ensure_eval(c.p, arm, split);
      if (c.blind.count(arm.name)) r.blind[split] = ensure_eval(c.p, arm, split, true);
    }
    // The inside of the models (embeddings, world samples) on each arm's first seed.
    if (arm.train_seed == 0 && !c.pilot) r.analysis = analyse_arm(c.p, arm);
    results.push_back(r);
  }
  const double seconds = study::seconds_since(start);
  StudyResult result;
  result.dir = c.p.dir;
  result.report = c.pilot ? study::write_pilot_report(c.p, c.bases, results, seconds)
                          : study::write_report(c.p, c.bases, results, seconds);
  result.seconds = seconds;
  return result;
}

}  // namespace

StudyResult run_study(const StudyOptions& options) {
  auto start = std::chrono::steady_clock::now();
  check(options.jobs >= 0, "study: --jobs ", options.jobs, " must be 0 (one per core) or more");
  Context c = make_context(options);
  if (!options.stage.empty()) {  // one stage, started by a study running stages side by side
    c.p.eval_workers = runtime_threads();
    run_stage(c, options.stage);
    return {};
  }
  fs::ensure_dir(c.p.dir);
  c.p.config.save(fs::join(c.p.dir, "config.yaml"));
  collect_data(c);  // the collectors already use every core
  const int jobs = resolve_workers(options.jobs);
  std::vector<study::Job> pending = jobs > 1 ? pending_jobs(c) : std::vector<study::Job>{};
  // "prepare" and the pixel pretraining are listed whether or not they have work (they check
  // themselves): with nothing else pending, run them here, and keep the schedule of the last
  // invocation that ran stages rather than one of a few no-ops.
  const bool only_self_checking = std::all_of(pending.begin(), pending.end(), [](const study::Job& j) {
    return j.name == "prepare" || j.name == "train " + kPixelPretrainRun;
  });
  if (jobs > 1 && !only_self_checking) {
    // 2-4. The rest as concurrent stage processes, each on its share of the cores: several
    // single-threaded trainings do more work per second than one on every core.
    study::JobRunner runner;
    runner.program = options.program;
    runner.slots = jobs;
    runner.threads = std::max(1, resolve_workers(0) / jobs);
    runner.log_dir = fs::join(c.p.dir, "logs");
    runner.schedule = fs::join(c.p.dir, "schedule.json");
    fs::ensure_dir(fs::join(c.p.dir, "figures"));
    runner.figure = fs::join(c.p.dir, "figures/schedule.png");
    runner.args = options.program_args;
    runner.args.insert(runner.args.end(), {"study", "--preset", options.preset, "--task", options.task, "--arms",
                                           options.arms, "--out", c.p.dir});
    if (options.pilot) runner.args.push_back("--pilot");
    runner.overrides = options.overrides;
    runner.run(pending);
  } else {
    if (jobs <= 1) std::filesystem::remove(fs::join(c.p.dir, "schedule.json"));  // of an earlier invocation
    if (!c.kinds_used.empty()) prepare_world(c);
    if (c.pixel_pretrain) ensure_pixel_pretrain(c.p, c.humans);
  }
  return finish(c, start);
}

}  // namespace egowam::pipeline
