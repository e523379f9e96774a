// egowam: command-line entry point. Parses, dispatches to the library, catches once.
#ifdef EGOWAM_WITH_HDF5
#include <H5Cpp.h>
#endif

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "egowam/core/allocator.h"
#include "egowam/core/config_schema.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "verbs.h"

namespace egowam::cli {
std::vector<Verb>& verb_registry() {
  static std::vector<Verb> verbs;
  return verbs;
}
std::vector<Verb>& bench_registry() {
  static std::vector<Verb> verbs;
  return verbs;
}
GlobalOptions& global_options() {
  static GlobalOptions options;
  return options;
}
}  // namespace egowam::cli

int main(int argc, char** argv) {
  using namespace egowam;
  const std::string allocator = tune_allocator();  // before LibTorch allocates anything
  CLI::App app{"egowam: World Action Model co-training on robot and egocentric human data"};
  app.require_subcommand(1);
  app.set_version_flag("--version", EGOWAM_VERSION);
  app.option_defaults()->always_capture_default();
  auto& global = cli::global_options();
  global.args.assign(argv + 1, argv + argc);
  app.add_option("--threads", global.threads, "intra-op threads (0: all cores)")->capture_default_str();
  app.add_flag("-q,--quiet", global.quiet, "only warnings and errors");
  app.add_flag("-v,--verbose", global.verbose, "debug output");
  app.add_flag("--allow-unknown", global.allow_unknown,
               "unknown config keys (in YAML files and overrides) warn instead of failing");
  app.fallthrough();
  app.parse_complete_callback([&] {
    if (global.quiet) set_log_level(LogLevel::kWarn);
    if (global.verbose) set_log_level(LogLevel::kDebug);
    set_allow_unknown_keys(global.allow_unknown);
    configure_runtime(global.threads);
    log_debug(allocator);
  });

  auto verbs = cli::verb_registry();
  std::sort(verbs.begin(), verbs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& verb : verbs) {
    CLI::App* sub = app.add_subcommand(verb.name, verb.help);
    sub->option_defaults()->always_capture_default();
    verb.setup(*sub);
  }

  auto benches = cli::bench_registry();
  if (!benches.empty()) {
    std::sort(benches.begin(), benches.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
    CLI::App* bench = app.add_subcommand("bench", "benchmarks (figures go to bench/RESULTS.md)");
    bench->require_subcommand(1);
    for (const auto& verb : benches) {
      CLI::App* sub = bench->add_subcommand(verb.name, verb.help);
      sub->option_defaults()->always_capture_default();
      verb.setup(*sub);
    }
  }

  // An unknown verb gets its own message (CLI11 would only say a subcommand is required).
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--threads") { ++i; continue; }
    if (!arg.empty() && arg[0] == '-') continue;
    auto all = app.get_subcommands([](const CLI::App*) { return true; });
    bool found = std::any_of(all.begin(), all.end(), [&](const CLI::App* sub) { return sub->get_name() == arg; });
    if (!found) {
      std::string known;
      for (const auto* sub : all) known += " " + sub->get_name();
      std::fprintf(stderr, "egowam: error: unknown verb '%s'; verbs:%s\n", arg.c_str(), known.c_str());
      return 2;
    }
    break;
  }

#ifdef EGOWAM_WITH_HDF5
  H5::Exception::dontPrint();
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "egowam: error: %s (see egowam --help)\n", e.what());
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "egowam: error: %s\n", e.what());
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "egowam: error: %s\n", e.what());
    return 1;
#ifdef EGOWAM_WITH_HDF5
  } catch (const H5::Exception& e) {
    std::fprintf(stderr, "egowam: error: HDF5: %s %s\n", e.getFuncName().c_str(), e.getDetailMsg().c_str());
    return 1;
#endif
  } catch (const std::exception& e) {
    // Torch's c10::Error carries a backtrace after the first line; keep the first line.
    std::string message = e.what();
    message = message.substr(0, message.find('\n'));
    std::fprintf(stderr, "egowam: error: %s\n", message.c_str());
    return 1;
  }
  return 0;
}
