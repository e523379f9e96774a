// Verbs of the model area: `egowam bench model`.
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/model/bench.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

BenchRegistrar model_bench("model",
                           "parameter counts, co-training step time, action-chunk latency and MFU of a model preset",
                           [](CLI::App& app) {
  auto preset = std::make_shared<std::string>("sim-small");
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto options = std::make_shared<model::ModelBenchOptions>();
  app.add_option("--preset", *preset, "preset name under configs/ or a YAML path")->capture_default_str();
  app.add_option("--batch", options->batch, "samples per embodiment per step")->capture_default_str();
  app.add_option("--steps", options->train_steps, "timed co-training steps")->capture_default_str();
  app.add_option("--latency-iters", options->latency_iters, "timed inferences at batch 1")->capture_default_str();
  app.add_option("--euler-steps", options->euler_steps, "Euler steps per action chunk")->capture_default_str();
  app.add_option("--profile", options->profile_top,
                 "also print the N ops with the most self time in a train step and an inference (0: off)")
      ->capture_default_str();
  app.add_option("--bench-threads", options->threads, "intra-op threads for the measurements")->capture_default_str();
  app.add_option("--device", options->device, "cpu | cuda | cuda:N")->capture_default_str();
  app.add_option("overrides", *overrides, "dotted overrides, key=value (e.g. model.world.head=flow3d)");
  app.callback([=] {
    Config config = Config::load(*preset);
    config.apply_overrides(*overrides);
    std::cout << model::format_model_bench(model::run_model_bench(config, *preset, *options));
  });
});

}  // namespace
}  // namespace egowam::cli
