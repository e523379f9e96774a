// Verbs of the model area: `egowam bench model`.
#include <iostream>

#include "egowam/core/config.h"
#include "egowam/core/error.h"
#include "egowam/core/fs.h"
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
  app.add_flag("--profile-shapes", options->profile_shapes, "profile rows per op and input shapes");
  app.add_option("--bench-threads", options->threads, "intra-op threads for the measurements")->capture_default_str();
  app.add_option("--device", options->device, "cpu | cuda | cuda:N")->capture_default_str();
  app.add_option("--precision", options->precision,
                 "fp32 | bf16 (autocast around the forward, as train.precision; MFU against a bf16 matmul peak)")
      ->capture_default_str();
  app.add_option("--tf32", options->tf32, "on CUDA, fp32 matmuls and convolutions in TF32 (as train.tf32)")
      ->capture_default_str();
  app.add_option("--optimizer", options->optimizer,
                 "flat: the trainer's FlatAdamW | torch: torch::optim::AdamW and clip_grad_norm_ (for A/B)")
      ->capture_default_str();
  app.add_option("--linear", options->linear,
                 "GEMM of the linear layers: auto (oneDNN's sgemm where libdnnl is loaded) | gemm | onednn (its inner-product primitive) | blas (for A/B)")
      ->capture_default_str();
  app.add_option("--attention", options->attention,
                 "attention products: heads (one BLAS call per head, forward and backward) | torch (for A/B)")
      ->capture_default_str();
  app.add_option("--inference-threads", options->inference_threads,
                 "inference: auto (per-task for small models) | per-op (every op on all threads) | per-task (each op on "
                 "one thread, the stems side by side) (for A/B)")
      ->capture_default_str();
  app.add_option("--shards", options->shards,
                 "slices of the batch trained side by side, one thread each (0: auto, one per thread for small stems)")
      ->capture_default_str();
  app.add_option("--draws", options->draws,
                 "the trunk's dropout masks: per-sample (from the batch's seeds, as training) | generator (the "
                 "device's generator) (for A/B)")
      ->capture_default_str();
  auto json = std::make_shared<std::string>();
  app.add_option("--json", *json, "also write the figures to this file as JSON (not with --compare)");
  auto compare = std::make_shared<bool>(false);
  app.add_flag("--compare", *compare,
               "the side-by-side harness's configurations (configs/bench/peer-small.yaml at batch 32, peer-paper.yaml "
               "at batch 4) and sim-small in one run, as one table (--preset, --batch and overrides do not apply)");
  app.add_option("overrides", *overrides, "dotted overrides, key=value (e.g. model.world.lambda=0.5)");
  app.callback([=] {
    if (*compare && !json->empty()) throw UsageError("bench model: --json does not go with --compare");
    if (*compare) {
      std::vector<std::pair<model::CompareConfig, model::ModelBenchResult>> rows;
      for (const auto& c : model::compare_configs()) {
        Config config = Config::load(c.preset);
        config.apply_overrides(c.overrides);
        model::ModelBenchOptions o = *options;
        o.batch = c.batch;
        rows.emplace_back(c, model::run_model_bench(config, c.preset, o));
        std::cout << c.name << ":\n" << model::format_model_bench(rows.back().second) << std::flush;
      }
      std::cout << model::format_model_compare(rows);
      return;
    }
    Config config = Config::load(*preset);
    config.apply_overrides(*overrides);
    const auto result = model::run_model_bench(config, *preset, *options);
    std::cout << model::format_model_bench(result);
    if (!json->empty()) fs::write_text_atomic(*json, model::model_bench_json(result, options->device));
  });
});

}  // namespace
}  // namespace egowam::cli
