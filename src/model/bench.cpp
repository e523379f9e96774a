#include "egowam/model/bench.h"


#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <time.h>

#include <nlohmann/json.hpp>

#include "egowam/core/device.h"
#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/core/percentile.h"
#include "egowam/core/runtime.h"
#include "egowam/model/autocast.h"
#include "egowam/model/dense.h"
#include "egowam/model/flat_adamw.h"
#include "egowam/model/flops.h"
#include "egowam/model/op_profile.h"
#include "egowam/model/parallel.h"
#include "egowam/model/wam.h"
#include "egowam/model/world_heads/world_head.h"

namespace egowam::model {
namespace {

using Clock = std::chrono::steady_clock;

// CPU seconds used by this process (all threads): on a shared machine it shows the work done
// independently of how long other processes kept the cores.
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---- Analytic forward FLOPs (2 per multiply-add) from matmul and conv shapes (model/flops.h). ----
using flops::attention;
using flops::block;
using flops::linear;

double conv(double in, double out, double k, double h_out, double w_out) { return 2 * in * out * k * k * h_out * w_out; }

// One image through the vision stem.
double vision_stem(const ModelConfig& m, double h, double w) {
  const double c = static_cast<double>(m.vision.base_width), d = static_cast<double>(m.trunk.width);
  const double t = static_cast<double>(m.vision.tokens);
  auto down = [](double x) { return std::floor((x - 1) / 2) + 1; };  // stride-2 output size
  h = down(h), w = down(w);
  double f = conv(3, c, 7, h, w);
  if (m.vision.max_pool) h = down(h), w = down(w);
  double in = c;
  const double widths[4] = {c, 2 * c, 4 * c, 8 * c};
  for (int s = 0; s < 4; ++s) {
    if (s > 0 && (s < 3 || m.vision.last_stride == 2)) h = down(h), w = down(w);
    f += conv(in, widths[s], 3, h, w) + conv(widths[s], widths[s], 3, h, w);  // first block
    if (s > 0 || in != widths[s]) f += conv(in, widths[s], 1, h, w);
    f += 2 * conv(widths[s], widths[s], 3, h, w);  // second block
    in = widths[s];
  }
  const double hw = h * w;
  f += conv(in, d, 1, h, w);
  f += linear(t, d, d) + linear(hw, d, 2 * d) + attention(t, hw, d) + linear(t, d, d) + 2 * linear(t, d, 4 * d);
  return f;
}

// Forward FLOPs of one sample of `spec` through stems, trunk and action head (+ `world` when given).
double forward_flops(const ModelConfig& m, const EmbodimentSpec& spec, const WorldHeadImpl* world, double action_evals) {
  const double d = static_cast<double>(m.trunk.width);
  double f = vision_stem(m, static_cast<double>(m.image_height), static_cast<double>(m.image_width)) *
             static_cast<double>(1 + spec.wrist_cameras);
  f += linear(1, static_cast<double>(spec.proprio_dim), static_cast<double>(m.proprio.hidden)) +
       linear(1, static_cast<double>(m.proprio.hidden), static_cast<double>(m.proprio.tokens) * d);
  const double n = static_cast<double>(m.vision.tokens * (1 + spec.wrist_cameras) + m.proprio.tokens +
                                       m.action_tokens + m.trunk_future_tokens());
  f += static_cast<double>(m.trunk.depth) * block(n, d, m.trunk.mlp_ratio);
  const auto& a = m.action_head;
  const double da = static_cast<double>(a.width), k = static_cast<double>(m.chunk_k);
  double head = linear(k, static_cast<double>(m.action_dim), da) + linear(1, 256, da) + linear(1, da, da) +
                static_cast<double>(a.depth) * block(k, da, 4.0, static_cast<double>(m.action_tokens), d) +
                linear(k, da, static_cast<double>(m.action_dim));
  f += action_evals * head;
  if (world) f += world->flops(m.future_tokens, m.trunk.width);
  return f;
}

// A synthetic batch of the configured shapes, with the world target of `world` when given.
EmbodimentBatch synthetic_batch(const ModelConfig& m, const EmbodimentSpec& spec, int64_t b,
                                const WorldHeadImpl* world) {
  EmbodimentBatch batch;
  batch.embodiment = spec.name;
  batch.ego = torch::rand({b, 3, m.image_height, m.image_width});
  if (spec.wrist_cameras > 0) batch.wrist = torch::rand({b, 2, 3, m.image_height, m.image_width});
  batch.proprio = torch::randn({b, spec.proprio_dim});
  batch.actions = torch::rand({b, m.chunk_k, m.action_dim}) * 2 - 1;
  // The flow-matching draws the loader gives every sample (train/loader.h).
  batch.flow_u = torch::rand({b});
  batch.flow_eps = torch::randn({b, m.chunk_k, m.action_dim});
  if (world) {
    batch.world = world->random_target(b, {m.image_height, m.image_width});
    batch.world.seeds = torch::randint(int64_t{1} << 40, {b}, torch::kInt64);
  }
  batch.seeds = torch::randint(int64_t{1} << 40, {b}, torch::kInt64);
  return batch;
}

// The best of `reps` 1024^3 float matmuls in GFLOP/s of wall time. Under contention from other
// processes a matmul stretches, so one short window can read low and an MFU above 100 %
// follows; the bench takes the better of two windows of 20, before and after the steps it
// divides by it, and warns when the MFU still exceeds 1.
double sgemm_gflops(const torch::Device& device, torch::ScalarType dtype, int reps = 20) {
  const int64_t n = device.is_cpu() ? 1024 : 8192;
  auto a = torch::randn({n, n}, torch::TensorOptions().device(device).dtype(dtype));
  auto b = torch::randn({n, n}, torch::TensorOptions().device(device).dtype(dtype));
  (void)torch::mm(a, b).sum().item<double>();  // warm-up (and, on a GPU, a sync)
  double best = 0;
  for (int rep = 0; rep < reps; ++rep) {
    auto start = Clock::now();
    auto c = torch::mm(a, b);
    if (!device.is_cpu()) (void)c[0][0].item<double>();  // waits for the device
    best = std::max(best, 2.0 * n * n * n / seconds_since(start) / 1e9);
  }
  return best;
}

// The same product through oneDNN's inner-product primitive (mkldnn_linear), as Dense layers
// run it on CPU; 0 where it does not apply.
double onednn_gflops(const torch::Device& device, int reps = 20) {
  if (!device.is_cpu() || !at::hasMKLDNN()) return 0;
  const int64_t n = 1024;
  auto a = torch::randn({n, n}), b = torch::randn({n, n});
  (void)at::mkldnn_linear(a.to_mkldnn(), b, {}).to_dense();  // warm-up: creates the primitive
  double best = 0;
  for (int rep = 0; rep < reps; ++rep) {
    auto start = Clock::now();
    auto c = at::mkldnn_linear(a.to_mkldnn(), b, {}).to_dense();
    best = std::max(best, 2.0 * n * n * n / seconds_since(start) / 1e9);
  }
  return best;
}


}  // namespace

double vision_stem_flops(const ModelConfig& m, double h, double w) { return vision_stem(m, h, w); }

ModelBenchResult run_model_bench(const Config& config, const std::string& preset, const ModelBenchOptions& opt) {
  // Every figure is a median over these counts: none of them may be empty (--steps 0 crashed).
  check(opt.batch >= 1, "bench model: --batch = ", opt.batch, ", expected at least 1");
  check(opt.train_steps >= 1, "bench model: --steps = ", opt.train_steps, ", expected at least 1");
  check(opt.warmup_steps >= 0, "bench model: warm-up steps = ", opt.warmup_steps, ", expected at least 0");
  check(opt.latency_iters >= 1, "bench model: --latency-iters = ", opt.latency_iters, ", expected at least 1");
  check(opt.euler_steps >= 1, "bench model: --euler-steps = ", opt.euler_steps, ", expected at least 1");
  ModelBenchResult r;
  r.threads = configure_runtime(opt.threads);
  seed_torch(opt.seed);
  const auto m = ModelConfig::from_config(config);
  r.preset = preset;
  r.world_head = m.world.head;
  r.batch = opt.batch;
  r.euler_steps = opt.euler_steps;
  r.image_height = m.image_height;
  r.image_width = m.image_width;

  const torch::Device device = parse_device(opt.device, "bench model --device");
  check(opt.precision == "fp32" || opt.precision == "bf16", "bench model: --precision '", opt.precision, "' (fp32 | bf16)");
  const bool bf16 = opt.precision == "bf16";
  check(!bf16 || opt.shards <= 1, "bench model: --shards ", opt.shards,
        " with --precision bf16: autocast is per thread, so a bf16 step runs whole (--shards 1)");
  check(opt.draws == "per-sample" || opt.draws == "generator", "bench model: --draws '", opt.draws,
        "' (per-sample | generator)");
  check(device.is_cpu() || opt.shards <= 1, "bench model: --shards ", opt.shards, " on ", device.str(),
        ": shards are slices of the step side by side on the CPU's threads (--shards 0 or 1)");
  check(opt.draws == "per-sample" || opt.shards <= 1, "bench model: --shards ", opt.shards,
        " with --draws generator: shards need per-sample draws (model/draws.h)");
  r.draws = opt.draws;
  const auto peak_dtype = bf16 ? torch::kBFloat16 : torch::kFloat32;
  r.precision = opt.precision;
  r.tf32 = device.is_cuda() && opt.tf32 && !bf16;
  if (device.is_cuda()) allow_tf32(opt.tf32);
  const KernelScope kernels({parse_dense_backend(opt.linear), parse_attention_kernel(opt.attention),
                             parse_inference_threads(opt.inference_threads)});
  r.linear = opt.linear;
  r.attention = opt.attention;
  r.inference_threads = opt.inference_threads;
  guard_convolution_gradients();  // after the checks: its warning must not precede their errors
  Wam wam(m);
  r.parameters["total"] = parameter_count(*wam);
  r.parameters["stem_ego"] = parameter_count(*wam, "stem_ego.");
  r.parameters["stems_wrist"] = parameter_count(*wam, "stem_wrist_");
  r.parameters["stems_proprio"] = parameter_count(*wam, "stem_proprio_");
  r.parameters["trunk"] = parameter_count(*wam, "trunk.");
  r.parameters["action_head"] = parameter_count(*wam, "action_head.");
  r.parameters["world_head"] = parameter_count(*wam, "world_head.");
  r.sgemm_gflops_before = sgemm_gflops(device, peak_dtype);
  const double onednn_before = bf16 ? 0 : onednn_gflops(device);  // an fp32 product: no bf16 peak
  wam->to(device);

  // Co-training steps on one robot and one human batch.
  std::vector<EmbodimentBatch> batches;
  for (const auto& spec : m.embodiments) {
    batches.push_back(synthetic_batch(m, spec, opt.batch, wam->world_head().get()));
    to_device(batches.back(), device);
  }
  check(opt.optimizer == "flat" || opt.optimizer == "torch", "bench model: --optimizer '", opt.optimizer,
        "' (flat | torch)");
  if (opt.draws == "generator")
    for (auto& b : batches) b.seeds = torch::Tensor();
  r.optimizer = opt.optimizer;
  r.shards = bf16 ? 1 : opt.shards > 0 ? opt.shards : wam->auto_shards(batches, r.threads);
  torch::optim::AdamW optimizer(wam->parameters(), torch::optim::AdamWOptions(1e-4));
  FlatAdamW flat(optimizer);
  // One step as the trainer takes it: gradients zeroed, forward, backward, clipped at norm 1, AdamW.
  auto train_step = [&] {
    const bool stock = opt.optimizer == "torch";
    if (stock)
      optimizer.zero_grad();
    else
      flat.zero_grad();
    LossTerms terms;
    if (bf16) {  // as the trainer: autocast around the forward only
      {
        Bf16Autocast autocast(device);
        terms = wam->loss(batches);
      }
      terms["total"].backward();
    } else {
      terms = wam->backward_sharded(batches, r.shards);
    }
    if (stock) {
      torch::nn::utils::clip_grad_norm_(wam->parameters(), 1.0);
      optimizer.step();
    } else {
      flat.bind();
      flat.clip_grad_norm(1.0);
      flat.step();
    }
    return terms;
  };
  std::vector<double> step_s, step_cpu_s;
  Progress progress("bench model: co-training steps (" + std::to_string(opt.warmup_steps) + " warm-up + " +
                        std::to_string(opt.train_steps) + " timed)",
                    opt.warmup_steps + opt.train_steps, "step");
  for (int i = 0; i < opt.warmup_steps + opt.train_steps; ++i) {
    auto start = Clock::now();
    const double cpu_start = process_cpu_s();
    auto terms = train_step();
    if (!device.is_cpu()) (void)terms["total"].item<double>();  // waits for the device
    if (i >= opt.warmup_steps) {
      step_s.push_back(seconds_since(start));
      step_cpu_s.push_back(process_cpu_s() - cpu_start);
    }
    progress.tick(1);
  }
  progress.finish();
  if (opt.profile_top > 0) {
    auto step = [&] { (void)train_step(); };
    r.profile += format_op_profile(profile_ops(step, opt.profile_reps, opt.profile_shapes),
                                   "train step (" + std::to_string(opt.batch) + " per embodiment)", opt.profile_top);
  }
  r.step_s_median = percentile(step_s, 0.5);
  r.step_s_min = *std::min_element(step_s.begin(), step_s.end());
  r.step_cpu_s_median = percentile(step_cpu_s, 0.5);
  r.samples_per_s = static_cast<double>(opt.batch * static_cast<int>(batches.size())) / r.step_s_median;
  double flops = 0;
  for (const auto& spec : m.embodiments) flops += static_cast<double>(opt.batch) * forward_flops(m, spec, wam->world_head().get(), 1);
  r.step_gflop = 3 * flops / 1e9;
  r.achieved_gflops = r.step_gflop / r.step_s_median;
  r.sgemm_gflops_after = sgemm_gflops(device, peak_dtype);
  r.sgemm_gflops = std::max(r.sgemm_gflops_before, r.sgemm_gflops_after);
  r.mfu = r.achieved_gflops / r.sgemm_gflops;
  r.onednn_gflops = bf16 ? 0 : std::max(onednn_before, onednn_gflops(device));
  r.mfu_best = r.achieved_gflops / std::max(r.sgemm_gflops, r.onednn_gflops);
  if (r.mfu > 1)
    log_warn("bench model: MFU ", r.mfu, " > 1: the sgemm peak was measured under contention (before ",
             r.sgemm_gflops_before, ", after ", r.sgemm_gflops_after, " GFLOP/s); rerun on an idle machine");

  // Action-only inference at batch 1 (the policy's path: no world head, eval mode).
  Wam policy(m, /*with_world_head=*/false);
  policy->eval();
  policy->to(device);
  pack_convolutions(*policy);  // as Policy::load
  c10::InferenceMode inference;  // as Policy::act
  const auto& robot = m.embodiments.back();  // the embodiment with the most inputs when sorted (robot)
  const EmbodimentSpec* rich = &robot;
  for (const auto& spec : m.embodiments)
    if (spec.wrist_cameras > rich->wrist_cameras) rich = &spec;
  auto obs = synthetic_batch(m, *rich, 1, nullptr);
  to_device(obs, device);
  std::vector<double> latency_ms, latency_cpu_ms;
  for (int i = 0; i < opt.latency_iters + 3; ++i) {
    auto noise = torch::randn({1, m.chunk_k, m.action_dim}).to(device);
    auto start = Clock::now();
    const double cpu_start = process_cpu_s();
    auto chunk = policy->sample_actions(obs, noise, opt.euler_steps).to(torch::kCPU);  // as the policy returns it
    if (i >= 3) {
      latency_ms.push_back(seconds_since(start) * 1e3);
      latency_cpu_ms.push_back((process_cpu_s() - cpu_start) * 1e3);
    }
  }
  if (opt.profile_top > 0) {
    auto infer = [&] {
      policy->sample_actions(obs, torch::randn({1, m.chunk_k, m.action_dim}).to(device), opt.euler_steps).to(torch::kCPU);
    };
    r.profile += format_op_profile(profile_ops(infer, 10 * opt.profile_reps, opt.profile_shapes), "inference (batch 1)", opt.profile_top);
  }
  r.latency_ms_p50 = percentile(latency_ms, 0.5);
  r.latency_ms_p99 = percentile(latency_ms, 0.99);
  r.latency_cpu_ms_p50 = percentile(latency_cpu_ms, 0.5);
  // The same inference by part: the stems and the trunk (encode), then the action head's steps.
  {
    std::vector<double> encode_ms, head_ms, stems_ms;
    auto sync = [&](const torch::Tensor& t) { if (!device.is_cpu()) (void)t.sum().item<double>(); };
    for (int i = 0; i < std::max(10, opt.latency_iters / 2) + 3; ++i) {
      auto noise = torch::randn({1, m.chunk_k, m.action_dim}).to(device);
      auto start = Clock::now();
      const auto stems_out = policy->vision_tokens(obs);
      const auto& ego = stems_out.front().second;
      sync(ego);
      const double stems = seconds_since(start) * 1e3;
      start = Clock::now();
      auto out = policy->encode(obs);
      sync(out.action);
      const double encode = seconds_since(start) * 1e3;
      start = Clock::now();
      IntraOpThreads threads(policy->per_task(obs.ego) ? 1 : 0);
      auto chunk = policy->action_head()->sample(out.action, noise, opt.euler_steps).to(torch::kCPU);
      const double head = seconds_since(start) * 1e3;
      if (i >= 3) stems_ms.push_back(stems), encode_ms.push_back(encode), head_ms.push_back(head);
    }
    const double stems = percentile(stems_ms, 0.5), encode = percentile(encode_ms, 0.5);
    r.latency_parts_ms["stems"] = stems;
    r.latency_parts_ms["trunk"] = std::max(0.0, encode - stems);
    r.latency_parts_ms["action head"] = percentile(head_ms, 0.5);
  }
  return r;
}

std::string format_model_bench(const ModelBenchResult& r) {
  std::ostringstream out;
  out << std::fixed;
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) < 1) load[0] = -1;
  out << "preset " << r.preset << ", world head " << r.world_head << ", images " << r.image_height << "x"
      << r.image_width << ", threads " << r.threads << ", load average " << std::setprecision(2) << load[0] << "\n";
  out << "parameters:";
  for (const auto& [part, n] : r.parameters) out << " " << part << "=" << n;
  out << "\n";
  out << std::setprecision(3) << "co-training step (" << r.batch << " per embodiment, " << r.precision
      << (r.tf32 ? " with TF32" : "") << ", " << r.optimizer
      << " AdamW, " << r.shards << (r.shards == 1 ? " shard" : " shards side by side") << ", " << r.draws
      << " dropout masks): median " << r.step_s_median
      << " s, min " << r.step_s_min << " s, process CPU " << r.step_cpu_s_median << " s, " << std::setprecision(1)
      << r.samples_per_s << " samples/s\n";
  out << std::setprecision(2) << "inference, batch 1, " << r.euler_steps << " Euler steps: p50 " << r.latency_ms_p50
      << " ms, p99 " << r.latency_ms_p99 << " ms, process CPU p50 " << r.latency_cpu_ms_p50 << " ms\n";
  if (!r.latency_parts_ms.empty()) {
    out << "inference by part, p50 (stems: the cameras alone; trunk: encode minus them):";
    for (const auto& [part, ms] : r.latency_parts_ms) out << " " << part << " " << ms << " ms";
    out << "\n";
  }
  out << std::setprecision(2) << "FLOPs (analytic, matmul+conv shapes, backward = 2x forward): " << r.step_gflop
      << " GFLOP/step, " << r.achieved_gflops << " GFLOP/s achieved, " << (r.precision == "bf16" ? "bf16" : r.tf32 ? "TF32" : "sgemm")
      << " matmul peak " << r.sgemm_gflops
      << " GFLOP/s (before " << r.sgemm_gflops_before << ", after " << r.sgemm_gflops_after << "), MFU " << std::setprecision(1) << 100 * r.mfu << " %";
  if (r.onednn_gflops > 0)
    out << "; oneDNN peak " << r.onednn_gflops << " GFLOP/s, MFU against the better peak " << 100 * r.mfu_best << " %";
  out << " (linear: " << r.linear << ", attention: " << r.attention << ", inference threads: " << r.inference_threads << ")\n";
  out << r.profile;
  return out.str();
}

std::string model_bench_json(const ModelBenchResult& r, const std::string& device) {
  nlohmann::json j;
  j["preset"] = r.preset;
  j["device"] = device;
  j["world_head"] = r.world_head;
  j["threads"] = r.threads;
  j["batch"] = r.batch;
  j["shards"] = r.shards;
  j["euler_steps"] = r.euler_steps;
  j["image"] = {r.image_height, r.image_width};
  j["parameters"] = r.parameters;
  j["precision"] = r.precision;
  j["tf32"] = r.tf32;
  j["optimizer"] = r.optimizer;
  j["draws"] = r.draws;
  j["linear"] = r.linear;
  j["attention"] = r.attention;
  j["inference_threads"] = r.inference_threads;
  j["step_s_median"] = r.step_s_median;
  j["step_s_min"] = r.step_s_min;
  j["step_cpu_s_median"] = r.step_cpu_s_median;
  j["samples_per_s"] = r.samples_per_s;
  j["latency_ms_p50"] = r.latency_ms_p50;
  j["latency_ms_p99"] = r.latency_ms_p99;
  j["latency_cpu_ms_p50"] = r.latency_cpu_ms_p50;
  j["latency_parts_ms"] = r.latency_parts_ms;
  j["step_gflop"] = r.step_gflop;
  j["achieved_gflops"] = r.achieved_gflops;
  j["peak_gflops"] = r.sgemm_gflops;
  j["peak_gflops_before"] = r.sgemm_gflops_before;
  j["peak_gflops_after"] = r.sgemm_gflops_after;
  j["mfu"] = r.mfu;
  j["onednn_gflops"] = r.onednn_gflops;
  j["mfu_best"] = r.mfu_best;
  return j.dump(2) + "\n";
}

std::vector<CompareConfig> compare_configs() {
  // The side-by-side harness's two configurations at its batches (configs/bench/peer-*.yaml),
  // and sim-small as the study trains it.
  return {
      {"peer-small", "bench/peer-small", {}, 32},
      {"peer-paper", "bench/peer-paper", {}, 4},
      {"sim-small", "sim-small", {}, 32},
  };
}

std::string format_model_compare(const std::vector<std::pair<CompareConfig, ModelBenchResult>>& rows) {
  std::ostringstream out;
  out << std::fixed;
  out << "| config | params | batch per embodiment | threads | shards | train step median (min) | samples/s | "
         "inference p50 / p99 | GFLOP/step | achieved / sgemm / oneDNN peak GFLOP/s | MFU (sgemm) | MFU (better peak) |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [c, r] : rows) {
    out << "| " << c.name << " | " << std::setprecision(2) << r.parameters.at("total") / 1e6 << " M | " << r.batch
        << " | " << r.threads << " | " << r.shards << " | " << std::setprecision(3) << r.step_s_median << " s (" << r.step_s_min << ") | "
        << std::setprecision(1) << r.samples_per_s << " | " << r.latency_ms_p50 << " / " << r.latency_ms_p99
        << " ms | " << std::setprecision(2) << r.step_gflop << " | " << std::setprecision(1) << r.achieved_gflops
        << " / " << r.sgemm_gflops << " / " << r.onednn_gflops << " | " << 100 * r.mfu << " % | " << 100 * r.mfu_best
        << " % |\n";
  }
  return out.str();
}

}  // namespace egowam::model
