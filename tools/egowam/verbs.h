#pragma once
// Verb registry for the egowam binary. Each tools/egowam/verbs_<area>.cpp registers its
// verbs with a static VerbRegistrar; a verb's setup adds its options and a callback that
// calls into the library. No logic lives here beyond parsing.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace egowam::cli {

struct Verb {
  std::string name;
  std::string help;
  std::function<void(CLI::App&)> setup;
};

std::vector<Verb>& verb_registry();

struct VerbRegistrar {
  VerbRegistrar(std::string name, std::string help, std::function<void(CLI::App&)> setup) {
    verb_registry().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

/// Sub-verbs of `egowam bench <name>`, registered the same way.
std::vector<Verb>& bench_registry();

struct BenchRegistrar {
  BenchRegistrar(std::string name, std::string help, std::function<void(CLI::App&)> setup) {
    bench_registry().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

/// `--checkpoint` into `target`: a checkpoint folder, or a run folder, its checkpoints/ or its
/// checkpoints/latest, each read as the run's latest checkpoint (run/run_dir.h).
CLI::Option* add_checkpoint_option(CLI::App& app, std::string& target, const std::string& help);

/// Options every verb shares; filled by main before callbacks run.
struct GlobalOptions {
  int threads = 0;  // 0: all cores
  bool quiet = false;
  bool verbose = false;
  bool allow_unknown = false;  // unknown config keys warn instead of failing
  std::vector<std::string> args;  // argv[1..], for verbs that start copies of this program
};
GlobalOptions& global_options();

}  // namespace egowam::cli
