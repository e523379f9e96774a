// Verbs of the data area: normaliser statistics and the data benchmark.
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/data/bench.h"
#include "egowam/data/relabel.h"
#include "egowam/data/stats.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar stats_verb("stats", "compute per-embodiment q01/q99 normaliser stats of a dataset into DATASET/stats.json",
                         [](CLI::App& app) {
  auto dataset = std::make_shared<std::string>();
  auto preset = std::make_shared<std::string>("sim-small");
  auto overrides = std::make_shared<std::vector<std::string>>();
  app.add_option("dataset", *dataset, "dataset folder (with manifest.json)")->required();
  app.add_option("overrides", *overrides, "dotted config overrides, key=value (e.g. data.rotation=rot6d)");
  app.add_option("-c,--config", *preset, "preset name under configs/ or a YAML path");
  app.callback([=] {
    Config config = Config::load(*preset);
    config.apply_overrides(*overrides);
    const data::NormalizerStats stats = data::run_stats(*dataset, config);
    std::cout << data::format_stats_table(stats);
    std::cout << "wrote " << *dataset << "/stats.json\n";
  });
});

VerbRegistrar relabel_verb("relabel", "copy a dataset with every episode relabelled as another embodiment (e.g. the "
                           "study's zero-gap control)",
                           [](CLI::App& app) {
  auto src = std::make_shared<std::string>();
  auto dst = std::make_shared<std::string>();
  auto o = std::make_shared<data::RelabelOptions>();
  app.add_option("dataset", *src, "dataset folder (with manifest.json)")->required();
  app.add_option("--embodiment", o->embodiment, "the new embodiment name")->required();
  app.add_option("--out", *dst, "destination folder")->required();
  app.add_flag("--overwrite", o->overwrite, "replace a dataset at --out");
  app.callback([=] {
    const int64_t n = data::relabel_dataset(*src, *dst, *o);
    std::cout << "wrote " << n << " episodes as '" << o->embodiment << "' to " << *dst << "\n";
  });
});

BenchRegistrar data_bench("data", "quantile statistics (values/s) and random-access chunk reads (samples/s)",
                          [](CLI::App& app) {
  auto options = std::make_shared<data::DataBenchOptions>();
  app.add_option("--dir", options->dir, "dataset folder to generate (default: a temporary folder)");
  app.add_option("--episodes", options->episodes, "episodes to generate (half robot, half human)");
  app.add_option("--length", options->length, "frames per episode");
  app.add_option("--samples", options->samples, "random-access samples to read");
  app.add_option("--chunk-k", options->k, "steps per action chunk");
  app.add_option("--quantile-values", options->quantile_rows, "rows of the in-memory quantile benchmark");
  app.add_option("--seed", options->seed, "seed");
  app.callback([=] { std::cout << data::run_data_bench(*options); });
});

}  // namespace
}  // namespace egowam::cli
