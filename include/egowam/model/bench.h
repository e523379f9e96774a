#pragma once
// `egowam bench model`: parameter counts per part, co-training step time, inference latency
// of one action chunk, and model FLOP utilisation against an sgemm peak measured in the
// same run. Torch-free so the CLI can call it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "egowam/core/config.h"

namespace egowam::model {

struct ModelBenchOptions {
  int threads = 2;           // intra-op threads for every measurement
  std::string device = "cpu";  // cpu | cuda | cuda:N (core/device.h)
  int batch = 32;            // per embodiment (robot + human)
  int train_steps = 10;      // timed co-training steps (after warm-up)
  int warmup_steps = 2;
  int latency_iters = 50;    // timed action-chunk inferences at batch 1
  int euler_steps = 10;
  int profile_top = 0;       // > 0: also profile a train step and an inference, this many ops each
  int profile_reps = 5;
  bool profile_shapes = false;  // profile rows per op and input shapes
  // flat: model::FlatAdamW (the trainer's); torch: torch::optim::AdamW with clip_grad_norm_, for A/B.
  std::string optimizer = "flat";
  // GEMM of the model's linear layers (model/dense.h): auto | gemm | onednn | blas, for A/B.
  std::string linear = "auto";
  // Attention products (model/attention.h): heads | torch, for A/B.
  std::string attention = "heads";
  // Intra-op threads at inference (model/parallel.h): auto | per-op | per-task, for A/B.
  std::string inference_threads = "auto";
  // Slices of the batch trained side by side (WamImpl::backward_sharded); 0: WamImpl::auto_shards.
  int shards = 0;
  // fp32 | bf16: bf16 autocast around the step's forward, as train.precision (model/autocast.h);
  // the peak is then a bf16 matmul's. One shard (autocast is per thread). The inference stays
  // fp32, as the policy runs.
  std::string precision = "fp32";
  // On CUDA: fp32 matmuls and convolutions in TF32 (core/device.h allow_tf32), as train.tf32.
  bool tf32 = true;
  // The trunk's dropout and drop-path masks: per-sample (from the batch's seeds, as the loader's
  // batches train; model/draws.h) | generator (the device's generator, no seeds), for A/B.
  std::string draws = "per-sample";
  uint64_t seed = 0;
};

struct ModelBenchResult {
  std::string preset, world_head;
  int threads = 0, batch = 0, euler_steps = 0, shards = 1;
  int64_t image_height = 0, image_width = 0;
  std::map<std::string, int64_t> parameters;  // total, stem_ego, stems_wrist, stems_proprio, trunk, action_head, world_head
  std::string optimizer, linear, attention, inference_threads, precision, draws;
  bool tf32 = false;  // TF32 was allowed (CUDA only)
  double step_s_median = 0, step_s_min = 0;   // one co-training step (forward, backward, clip at 1, AdamW)
  double step_cpu_s_median = 0;               // process CPU seconds per step (all threads)
  double samples_per_s = 0;                   // 2 batch / step_s_median
  double latency_ms_p50 = 0, latency_ms_p99 = 0, latency_cpu_ms_p50 = 0;
  double step_gflop = 0;                      // analytic: forward matmul/conv FLOPs x 3 (backward = 2x forward)
  double achieved_gflops = 0;                 // step_gflop / step_s_median
  double sgemm_gflops = 0;                    // peak of a 1024^3 (GPU: 8192^3) matmul in the step's
                                              // precision (fp32, TF32 where allowed, or bf16), same
                                              // threads: the better of the windows before and after the steps
  double sgemm_gflops_before = 0, sgemm_gflops_after = 0;
  double mfu = 0;                             // achieved / sgemm peak
  // The same 1024^3 product through oneDNN (what Dense layers and the convolutions run on CPU),
  // better of the two windows; 0 where it does not apply (CUDA, LibTorch without oneDNN).
  double onednn_gflops = 0;
  double mfu_best = 0;                        // achieved / the better of the two peaks
  // Inference p50 per part, batch 1 (ms): "stems" (the cameras), "trunk" (with the proprio stem), "action head"
  // (its Euler steps, with the keys and values over the trunk's tokens computed once).
  std::map<std::string, double> latency_parts_ms;
  std::string profile;                        // per-op tables when profile_top > 0
};

struct ModelConfig;

/// Analytic forward FLOPs (2 per multiply-add) of one h x w image through the vision stem of `m`,
/// following its max-pool and last stride.
double vision_stem_flops(const ModelConfig& m, double h, double w);

/// Runs the benchmark for `config` (a resolved preset); synthetic inputs of the configured shapes.
ModelBenchResult run_model_bench(const Config& config, const std::string& preset, const ModelBenchOptions& options);

/// A human-readable report (one line per figure).
std::string format_model_bench(const ModelBenchResult& result);

/// The result as one JSON object (every figure by the field's name; `--json`, for scripts such
/// as scripts/device-check.sh), with the device it ran on.
std::string model_bench_json(const ModelBenchResult& result, const std::string& device);

/// One configuration of `bench model --compare`: a preset, overrides on it, and its batch.
struct CompareConfig {
  std::string name, preset;
  std::vector<std::string> overrides;
  int batch = 32;
};

/// The configurations of the side-by-side harness with EgoVerse's model code (../shared/peer):
/// `peer-small` (configs/bench/peer-small.yaml, batch 32 per embodiment) and `peer-paper`
/// (configs/bench/peer-paper.yaml, batch 4), which tests/model/bench_presets_test.cpp holds
/// equal to the harness's overrides, and `sim-small` as shipped.
std::vector<CompareConfig> compare_configs();

/// A markdown table, one row per configuration, with each run's own sgemm peak.
std::string format_model_compare(const std::vector<std::pair<CompareConfig, ModelBenchResult>>& rows);

}  // namespace egowam::model
