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
#include "egowam/targets/target_kind.h"
#include "pipeline/study/jobs.h"
#include "pipeline/study/report.h"
#include "pipeline/study/slurm.h"
#include "pipeline/study/stages.h"

namespace egowam::pipeline {

std::vector<StudyArm> study_arms(const std::string& selection) {
  const auto& named = study::named_arm_sets();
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
      std::string sets;
      for (const auto& [set, members] : named) sets += set + ", ";
      fail("study: unknown arm '", name, "'; arms: ", sets, "all,", known,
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
  const auto& all = study::all_comparisons();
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
  std::set<std::string> pretrained_heads;  // heads whose video-prediction pretraining an arm starts from
  bool any_head = false, pilot = false;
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
  for (const auto& a : c.arms)
    if (a.pretrained_head) c.pretrained_heads.insert(a.head);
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
  // Each encoder a used kind reads, in registry order, pretrained once on all of those frames.
  Config encoder_config = p.config;
  for (const auto& encoder : encoder_registry()) {
    const bool used = std::any_of(kinds_used.begin(), kinds_used.end(),
                                  [&](const std::string& kind) { return targets::target_kind(kind).encoder == encoder.name; });
    if (!used || study::encoder_current(p, encoder.name, encoder.options, datasets)) continue;
    auto report = timed(p, "pretrain " + encoder.name,
                        [&] { return encoder.pretrain(encoder_config, datasets, p.encoder(encoder.name)); });
    study::record_encoder(p, encoder.name, encoder.options, datasets);
    log_info("study: encoder ", encoder.name, ": ", report.summary());
  }
  Config target_config = p.config;
  for (const auto& kind : targets::target_kind_registry())
    if (!kind.encoder.empty()) target_config.set(kind.weights_key, p.encoder(kind.encoder));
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

// The head whose pretraining run `run` is ("" if none is).
std::string pretrained_head_of(const Context& c, const std::string& run) {
  for (const auto& head : c.pretrained_heads)
    if (run == c.p.head_pretrain_run(head)) return head;
  return "";
}

void train_arm(const Context& c, const StudyArm& arm) {
  ensure_run(c.p, arm.name, c.p.train_steps, [&] { return arm_config(c.p, arm); }, "arm " + arm.name + " (" + arm.label + ")");
}

const StudyArm& find_arm(const Context& c, const std::string& name, const std::string& stage) {
  for (const auto& a : c.arms)
    if (a.name == name) return a;
  fail("study --stage '", stage, "': arm '", name, "' is not among --arms ", "(", c.arms.size(), " arms)");
}

// One stage in this process: "prepare", "train <arm>", "train <head>_pretrain", "eval <arm>/<split>",
// "eval <arm>/<split>/blind".
void run_stage(const Context& c, const std::string& stage) {
  const size_t space = stage.find(' ');
  const std::string verb = stage.substr(0, space);
  const std::string what = space == std::string::npos ? "" : stage.substr(space + 1);
  if (verb == "collect" && what.empty()) {
    collect_data(c);
  } else if (verb == "prepare" && what.empty()) {
    prepare_world(c);
  } else if (const std::string head = verb == "train" ? pretrained_head_of(c, what) : ""; !head.empty()) {
    ensure_head_pretrain(c.p, head, c.humans);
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
  for (const auto& head : c.pretrained_heads)
    jobs.push_back({"train " + p.head_pretrain_run(head), {"prepare"}, 1});  // checks itself
  auto listed = [&](const std::string& name) {
    return std::any_of(jobs.begin(), jobs.end(), [&](const study::Job& j) { return j.name == name; });
  };
  for (const auto& arm : c.arms) {
    const std::string train = "train " + arm.name;
    // Longer runs first: co-training adds a second batch, a world head its loss.
    const int cost = 1 + (arm.human.empty() ? 0 : 1) + (arm.head == "none" ? 0 : 1);
    std::vector<std::string> after;
    if (needs_encoders(arm) && encoders) after.push_back("prepare");
    if (arm.pretrained_head) after.push_back("train " + p.head_pretrain_run(arm.head));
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

// A stage's argv after the program and its --threads: global options, the verb and the study's
// own options (the local and the SLURM launcher add --stage S and the overrides).
static std::vector<std::string> stage_args(const StudyOptions& options, const std::string& dir) {
  std::vector<std::string> args = options.program_args;
  args.insert(args.end(), {"study", "--preset", options.preset, "--task", options.task, "--arms", options.arms, "--out", dir});
  if (options.pilot) args.push_back("--pilot");
  return args;
}

// The study's stages as SLURM jobs: collection first, every other stage after the ones it
// reads, the report last (study/slurm.h). Returns once queued, or with `wait` once all ended.
StudyResult run_on_slurm(const Context& c, const StudyOptions& options) {
  const std::string dir = std::filesystem::absolute(c.p.dir).lexically_normal().string();
  std::vector<study::Job> jobs = pending_jobs(c);
  for (auto& j : jobs) j.after.push_back("collect");
  jobs.insert(jobs.begin(), {"collect", {}, 0});
  study::SlurmLauncher launcher;
  launcher.study_dir = dir;
  launcher.program = options.program.empty() ? std::filesystem::read_symlink("/proc/self/exe").string()
                                             : std::filesystem::absolute(options.program).string();
  launcher.resources = c.p.slurm;
  launcher.resources.extra.insert(launcher.resources.extra.end(), options.sbatch_args.begin(), options.sbatch_args.end());
  launcher.args = stage_args(options, dir);
  launcher.overrides = options.overrides;
  // The report: this study run locally in its own job, with every stage done.
  std::vector<std::string> report = launcher.args;
  report.insert(report.end(), {"--jobs", "1"});
  report.insert(report.end(), options.overrides.begin(), options.overrides.end());
  const std::vector<std::string> ids = launcher.submit(jobs, report);
  StudyResult result;
  result.dir = c.p.dir;
  if (!options.wait) {
    log_info("study: ", ids.size(), " SLURM jobs queued; follow them with `egowam study --status ", dir,
             "`, cancel them with --cancel; rerun this command to requeue what failed");
    return result;
  }
  study::slurm_wait(dir, ids, 2.0);
  result.report = fs::join(c.p.dir, c.pilot ? "pilot.md" : "report.md");
  return result;
}

bool study_status(const std::string& dir, std::ostream& out) { return study::slurm_status(dir, out); }

int study_cancel(const std::string& dir) { return study::slurm_cancel(dir); }

StudyResult run_study(const StudyOptions& options) {
  auto start = std::chrono::steady_clock::now();
  check(options.jobs >= 0, "study: --jobs ", options.jobs, " must be 0 (one per core) or more");
  check(options.launcher == "local" || options.launcher == "slurm", "study: --launcher '", options.launcher,
        "' (expected local or slurm)");
  Context c = make_context(options);
  if (!options.stage.empty()) {  // one stage, started by a study running stages side by side
    c.p.eval_workers = runtime_threads();
    run_stage(c, options.stage);
    return {};
  }
  fs::ensure_dir(c.p.dir);
  c.p.config.save(fs::join(c.p.dir, "config.yaml"));
  if (options.launcher == "slurm") return run_on_slurm(c, options);
  collect_data(c);  // the collectors already use every core
  const int jobs = resolve_workers(options.jobs);
  std::vector<study::Job> pending = jobs > 1 ? pending_jobs(c) : std::vector<study::Job>{};
  // "prepare" and the heads' pretraining are listed whether or not they have work (they check
  // themselves): with nothing else pending, run them here, and keep the schedule of the last
  // invocation that ran stages rather than one of a few no-ops.
  const bool only_self_checking = std::all_of(pending.begin(), pending.end(), [&](const study::Job& j) {
    return j.name == "prepare" || (j.name.rfind("train ", 0) == 0 && !pretrained_head_of(c, j.name.substr(6)).empty());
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
    runner.args = stage_args(options, c.p.dir);
    runner.overrides = options.overrides;
    runner.run(pending);
  } else {
    if (jobs <= 1) std::filesystem::remove(fs::join(c.p.dir, "schedule.json"));  // of an earlier invocation
    if (!c.kinds_used.empty()) prepare_world(c);
    for (const auto& head : c.pretrained_heads) ensure_head_pretrain(c.p, head, c.humans);
  }
  return finish(c, start);
}

}  // namespace egowam::pipeline
