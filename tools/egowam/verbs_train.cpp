// Verbs of the training area: train (and --resume).
#include <filesystem>
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/runtime.h"
#include "egowam/train/bench.h"
#include "egowam/train/distributed.h"
#include "egowam/train/trainer.h"
#include "egowam/train/validate.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar train_verb("train", "co-train a WAM (or BC) policy on robot + human datasets", [](CLI::App& app) {
  auto preset = std::make_shared<std::string>();
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>("runs/train");
  auto resume_dir = std::make_shared<std::string>();
  auto nproc = std::make_shared<int>(1);
  auto device = std::make_shared<std::string>();
  app.add_option("config", *preset, "preset name under configs/ or a YAML path (not with --resume)");
  app.add_option("overrides", *overrides, "dotted overrides, key=value (with --resume: train.* only)");
  app.add_option("--out", *out, "run folder to create");
  app.add_option("--resume", *resume_dir, "continue the run in this folder from its latest checkpoint");
  app.add_option("--nproc", *nproc,
                 "data-parallel ranks on this machine (c10d Gloo), each with --threads / N intra-op threads and "
                 "train.batch samples per step; 1: one process. Under torchrun or srun leave it at 1: the ranks "
                 "come from RANK/WORLD_SIZE or SLURM_PROCID/SLURM_NTASKS")
      ->check(CLI::Range(1, 1024));
  app.add_option("--device", *device, "cpu | cuda | cuda:N: sets train.device (ranks: a bare cuda is cuda:LOCAL_RANK)");
  app.callback([=] {
    if (*nproc > 1) {
      check(!train::world_from_environment().distributed(), "train: --nproc ", *nproc,
            " inside a launch that already has ranks (RANK/WORLD_SIZE or SLURM_NTASKS set)");
      train::LaunchOptions launch;
      launch.nproc = *nproc;
      const int threads = std::max(1, resolve_workers(global_options().threads) / *nproc);
      launch.args = {"--threads", std::to_string(threads)};
      const auto& args = global_options().args;
      for (size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--threads" || args[i] == "--nproc") { ++i; continue; }
        if (args[i].rfind("--threads=", 0) == 0 || args[i].rfind("--nproc=", 0) == 0) continue;
        launch.args.push_back(args[i]);
      }
      if (train::launch_local(launch) != 0) fail("train --nproc ", *nproc, ": a rank failed (above)");
      return;
    }

    train::TrainResult result;
    std::vector<std::string> device_override;
    if (!device->empty()) device_override.push_back("train.device=" + *device);
    if (!resume_dir->empty()) {
      // A positional that looks like an override belongs to the overrides.
      std::vector<std::string> all = *overrides;
      if (!preset->empty()) all.insert(all.begin(), *preset);
      all.insert(all.end(), device_override.begin(), device_override.end());
      result = train::resume(*resume_dir, all);
    } else {
      if (preset->empty()) fail_usage("train: give a config (preset or YAML file) or --resume RUN");
      Config config = Config::load(*preset);
      config.apply_overrides(*overrides);
      config.apply_overrides(device_override);
      result = train::train(config, *out);
    }
    if (train::world_from_environment().rank == 0)  // one summary for a data-parallel run
      std::cout << "trained steps " << result.first_step << ".." << result.last_step << " in " << result.run_dir
                << "\ncheckpoint: " << result.checkpoint << "\n";
  });
});

VerbRegistrar validate_verb("validate", "held-out action (and world) losses of a checkpoint, as train.val logs them",
                            [](CLI::App& app) {
  auto o = std::make_shared<train::ValidateOptions>();
  auto data = std::make_shared<std::vector<std::string>>();
  add_checkpoint_option(app, o->checkpoint, "checkpoint folder (a run's checkpoints/step_N)")->required();
  app.add_option("--data", *data,
                 "EMBODIMENT=DATASET, repeatable: held-out datasets (default: the run's train.val.data)");
  app.add_option("--samples", o->samples, "frames per embodiment, spread evenly");
  app.add_option("--weights", o->weights, "raw (what training validates) | ema | auto")
      ->check(CLI::IsMember({"auto", "raw", "ema"}));
  app.add_option("--device", o->device, "cpu | cuda | cuda:N");
  app.callback([=] {
    for (const auto& item : *data) {
      const size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
        fail_usage("validate: --data '", item, "' is not EMBODIMENT=DATASET");
      o->data[item.substr(0, eq)].push_back(item.substr(eq + 1));
    }
    for (const auto& [name, value] : train::validate_checkpoint(*o)) std::cout << name << " " << value << "\n";
  });
});

BenchRegistrar train_bench("train", "data-parallel scaling: 1 vs N local ranks (steps/s, samples/s, efficiency, all-reduce)",
                           [](CLI::App& app) {
  auto o = std::make_shared<train::TrainBenchOptions>();
  app.add_option("config", o->config, "training preset or YAML");
  app.add_option("overrides", o->overrides, "key=value for every run");
  app.add_option("--nproc", o->nproc, "rank counts to run (the first is the baseline)")->delimiter(',');
  app.add_option("--threads-per-rank", o->threads_per_rank, "intra-op threads of each rank");
  app.add_option("--steps", o->steps, "steps per run (the first fifth is not timed)");
  app.add_option("--episodes", o->episodes, "synthetic episodes per embodiment");
  app.add_option("--dir", o->dir, "working folder (default: a temporary one)");
  app.callback([=] {
    o->binary = std::filesystem::read_symlink("/proc/self/exe").string();
    std::cout << train::run_train_bench(*o);
  });
});

}  // namespace
}  // namespace egowam::cli
