// Verbs of the targets area: encoder pretraining, target caches, pictures, benchmark.
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/targets/cache.h"
#include "egowam/targets/target_kind.h"
#include "egowam/pipeline/pretrain.h"
#include "egowam/targets/viz.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

struct ConfigArgs {
  std::string preset = "smoke";
  std::vector<std::string> overrides;
  Config load() const {
    Config config = Config::load(preset);
    config.apply_overrides(overrides);
    return config;
  }
};

void add_config_options(CLI::App& app, const std::shared_ptr<ConfigArgs>& args) {
  app.add_option("--preset", args->preset, "preset under configs/ or a YAML path")->capture_default_str();
  app.add_option("--set", args->overrides, "dotted config overrides, key=value (repeatable)");
}

// The kinds' names as a help text lists them ("a,b,c").
std::string kind_list(const char* separator) {
  std::string out;
  for (const auto& k : targets::target_kinds()) out += (out.empty() ? "" : separator) + k;
  return out;
}

void add_pretrain(const pipeline::Encoder& encoder) {
  static std::vector<std::unique_ptr<VerbRegistrar>> keep;
  keep.push_back(std::make_unique<VerbRegistrar>("pretrain-" + encoder.name, encoder.help, [encoder](CLI::App& app) {
    auto args = std::make_shared<ConfigArgs>();
    auto datasets = std::make_shared<std::vector<std::string>>();
    auto out = std::make_shared<std::string>();
    app.add_option("datasets", *datasets, "dataset folders (manifest.json) whose ego frames to train on")->required();
    app.add_option("--out", *out, "output weights (.safetensors); the resolved config goes to <out>.yaml")->required();
    add_config_options(app, args);
    app.callback([=] { encoder.pretrain(args->load(), *datasets, *out); });
  }));
}

struct Registrations {
  Registrations() {
    for (const auto& encoder : pipeline::encoder_registry()) add_pretrain(encoder);
  }
} registrations;

VerbRegistrar prepare_verb("prepare", "compute world-target caches (" + kind_list(", ") + ") under DATASET/targets/",
                           [](CLI::App& app) {
  auto args = std::make_shared<ConfigArgs>();
  auto dataset = std::make_shared<std::string>();
  auto kinds = std::make_shared<std::string>(targets::target_kinds().front());
  auto force = std::make_shared<bool>(false);
  app.add_option("dataset", *dataset, "dataset folder (manifest.json)")->required();
  app.add_option("--targets", *kinds, "comma-separated kinds: " + kind_list(","))->capture_default_str();
  app.add_flag("--force", *force, "recompute up-to-date caches too");
  add_config_options(app, args);
  app.callback([=] {
    targets::prepare_targets(args->load(), *dataset, targets::parse_target_kinds(*kinds), *force);
  });
});

VerbRegistrar viz_verb("viz-targets", "write PNGs of an episode's world targets, one per kind that draws one",
                       [](CLI::App& app) {
  auto args = std::make_shared<ConfigArgs>();
  auto episode = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("viz-targets");
  auto t = std::make_shared<int64_t>(0);
  app.add_option("episode", *episode, "episode file (.h5)")->required();
  app.add_option("--out", *out, "output folder")->capture_default_str();
  app.add_option("--t", *t, "timestep")->capture_default_str();
  add_config_options(app, args);
  app.callback([=] { targets::viz_targets(args->load(), *episode, *out, *t); });
});

BenchRegistrar bench_targets("targets", "world targets per second of each kind on a dataset", [](CLI::App& app) {
  auto args = std::make_shared<ConfigArgs>();
  auto dataset = std::make_shared<std::string>();
  auto kinds = std::make_shared<std::string>(targets::target_kinds().front());
  auto episodes = std::make_shared<int>(4);
  app.add_option("dataset", *dataset, "dataset folder (manifest.json)")->required();
  app.add_option("--targets", *kinds, "comma-separated kinds: " + kind_list(","))->capture_default_str();
  app.add_option("--episodes", *episodes, "episodes to time")->capture_default_str();
  add_config_options(app, args);
  app.callback([=] { targets::bench_targets(args->load(), *dataset, targets::parse_target_kinds(*kinds), *episodes); });
});

}  // namespace
}  // namespace egowam::cli
