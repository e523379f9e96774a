#include "egowam/serve/bench.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <thread>

#include "egowam/core/config.h"
#include "egowam/core/log.h"
#include "egowam/core/runtime.h"
#include "egowam/model/checkpoint.h"
#include "egowam/model/wam.h"
#include "egowam/serve/client.h"
#include "egowam/serve/server.h"

namespace egowam::serve {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

LatencyStats stats_of(std::vector<double> ms) {
  LatencyStats s;
  if (ms.empty()) return s;
  std::sort(ms.begin(), ms.end());
  s.count = static_cast<int64_t>(ms.size());
  s.p50_ms = ms[ms.size() / 2];
  s.p99_ms = ms[std::min(ms.size() - 1, static_cast<size_t>(std::ceil(0.99 * static_cast<double>(ms.size()))) - 1)];
  double sum = 0;
  for (double x : ms) sum += x;
  s.mean_ms = sum / static_cast<double>(ms.size());
  return s;
}

// Unit quantile ranges: the normaliser's arithmetic runs as for a trained checkpoint.
data::NormalizerStats unit_stats(const model::ModelConfig& m) {
  data::NormalizerStats stats;
  for (const auto& e : m.embodiments) {
    data::QuantileRange action, proprio;
    action.q01.assign(static_cast<size_t>(m.action_dim), -1.0);
    action.q99.assign(static_cast<size_t>(m.action_dim), 1.0);
    proprio.q01.assign(static_cast<size_t>(e.proprio_dim), -1.0);
    proprio.q99.assign(static_cast<size_t>(e.proprio_dim), 1.0);
    stats.ranges[e.name]["action"] = action;
    stats.ranges[e.name]["proprio"] = proprio;
  }
  return stats;
}

// A robot observation at the model's image size with a deterministic pattern.
struct BenchObservation {
  std::vector<uint8_t> ego, wrist;
  policy::Observation obs;
};

void make_observation(const ModelSpec& spec, BenchObservation& b) {
  const auto& robot = spec.embodiment(spec.default_embodiment());
  const size_t n = static_cast<size_t>(spec.image_height * spec.image_width * 3);
  b.ego.resize(n);
  b.wrist.resize(n);
  for (size_t i = 0; i < n; ++i) {
    b.ego[i] = static_cast<uint8_t>((i * 7) % 251);
    b.wrist[i] = static_cast<uint8_t>((i * 13) % 253);
  }
  const int h = static_cast<int>(spec.image_height), w = static_cast<int>(spec.image_width);
  b.obs.embodiment = robot.name;
  b.obs.ego = {b.ego.data(), h, w};
  if (robot.wrist_cameras > 0) b.obs.wrist = {{b.wrist.data(), h, w}, {b.wrist.data(), h, w}};
  for (int64_t i = 0; i < robot.proprio_dim; ++i) b.obs.proprio.push_back(0.05f * static_cast<float>(i));
}

// Requests a measurement times: `iters`, fewer when `one_ms` each would overrun the budget.
int iterations(const ServeBenchOptions& o, double one_ms) {
  const int by_budget = static_cast<int>(o.budget_s * 1000.0 / std::max(one_ms, 1e-3));
  return std::max(10, std::min(o.iters, by_budget));
}

ServeBenchRow bench_preset(const std::string& preset, const ServeBenchOptions& o) {
  ServeBenchRow row;
  row.preset = preset;
  const Config config = Config::load(preset);
  const auto m = model::ModelConfig::from_config(config);
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("egowam_bench_serve_" + std::to_string(::getpid()) + "_" + preset))
          .string();
  std::filesystem::remove_all(dir);
  {
    model::Wam wam(m, /*with_world_head=*/false);
    model::save_checkpoint(dir, *wam, config, unit_stats(m));
  }
  policy::PolicyOptions po;
  po.steps = o.steps;
  policy::Policy local = policy::Policy::load(dir, po);
  row.parameters = local.parameter_count();
  const ModelSpec spec = model_spec(local, dir, o.steps);
  row.chunk_k = spec.chunk_k;
  row.action_dim = spec.action_dim;
  row.image_size = spec.image_height;
  row.euler_steps = spec.euler_steps;
  BenchObservation b;
  make_observation(spec, b);
  row.request_bytes = static_cast<int64_t>(request_message(b.obs, 1).size());

  // In process and through a loopback server (its own copy of the policy), interleaved
  // request by request so that both see the same machine load.
  ServerOptions so;
  so.host = "127.0.0.1";
  so.port = 0;
  Server server(policy::Policy::load(dir, po), spec, so);
  const std::string url = "ws://127.0.0.1:" + std::to_string(server.port());
  Client client = Client::connect(url);
  std::vector<double> warm;
  for (int i = 0; i < 5; ++i) {
    client.act(b.obs);
    const auto t = Clock::now();
    local.act(b.obs);
    warm.push_back(ms_since(t));
  }
  const int n = iterations(o, 2 * stats_of(warm).p50_ms);
  Progress progress("bench serve " + preset, n, "req");
  std::vector<double> in_process, rtt, infer, overhead;
  for (int i = 0; i < n; ++i) {
    auto t = Clock::now();
    local.act(b.obs);
    in_process.push_back(ms_since(t));
    ServerTiming timing;
    t = Clock::now();
    client.act(b.obs, std::nullopt, &timing);
    const double rt = ms_since(t);
    rtt.push_back(rt);
    infer.push_back(timing.infer_ms);
    overhead.push_back(rt - timing.infer_ms);
    progress.tick();
  }
  progress.finish();
  row.in_process = stats_of(in_process);
  row.round_trip = stats_of(rtt);
  row.server_infer = stats_of(infer);
  row.overhead = stats_of(overhead);
  row.reply_bytes = static_cast<int64_t>(action_reply(client.act(b.obs), {}).size());
  client.close();

  // Throughput: 1 client, then `clients` clients each sending the same number of requests.
  auto throughput = [&](int clients, std::vector<double>& latencies) {
    const int per_client = std::max(10, n / clients);
    std::vector<std::vector<double>> per(static_cast<size_t>(clients));
    std::vector<Client> connected;
    for (int c = 0; c < clients; ++c) connected.push_back(Client::connect(url));
    const auto start = Clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&, c] {
        for (int i = 0; i < per_client; ++i) {
          const auto t = Clock::now();
          connected[static_cast<size_t>(c)].act(b.obs);
          per[static_cast<size_t>(c)].push_back(ms_since(t));
        }
      });
    }
    for (auto& t : threads) t.join();
    const double seconds = ms_since(start) / 1000.0;
    for (const auto& p : per) latencies.insert(latencies.end(), p.begin(), p.end());
    return static_cast<double>(clients * per_client) / seconds;
  };
  std::vector<double> one, many;
  row.rps_1 = throughput(1, one);
  row.rps_n = throughput(o.clients, many);
  row.round_trip_n = stats_of(many);
  server.stop();
  std::filesystem::remove_all(dir);
  return row;
}

}  // namespace

ServeBenchResult run_serve_bench(const ServeBenchOptions& options) {
  ServeBenchResult r;
  r.threads = configure_runtime(options.threads);
  r.clients = options.clients;
  for (const auto& preset : options.presets) r.rows.push_back(bench_preset(preset, options));
  return r;
}

std::string format_serve_bench(const ServeBenchResult& r) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2);
  out << "intra-op threads: " << r.threads << "; loopback; one model thread (requests queued)\n\n";
  out << "| preset | params | chunk | image | Euler | request / reply bytes | n | in-process p50 / p99 ms "
         "| round trip p50 / p99 ms | server infer p50 ms | overhead (round trip - infer) p50 / p99 ms "
         "| req/s 1 client | req/s "
      << r.clients << " clients | round trip p50 / p99 ms, " << r.clients << " clients |\n";
  out << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& row : r.rows) {
    out << "| " << row.preset << " | " << row.parameters << " | " << row.chunk_k << "x" << row.action_dim << " | "
        << row.image_size << " | " << row.euler_steps << " | " << row.request_bytes << " / " << row.reply_bytes
        << " | " << row.round_trip.count << " | " << row.in_process.p50_ms << " / " << row.in_process.p99_ms << " | "
        << row.round_trip.p50_ms << " / " << row.round_trip.p99_ms << " | " << row.server_infer.p50_ms << " | "
        << row.overhead.p50_ms << " / " << row.overhead.p99_ms << " | " << row.rps_1 << " | " << row.rps_n << " | "
        << row.round_trip_n.p50_ms << " / " << row.round_trip_n.p99_ms << " |\n";
  }
  out << "\noverhead p50 vs in process: round-trip p50 - in-process p50 =";
  for (const auto& row : r.rows) out << " " << row.preset << " " << row.round_trip.p50_ms - row.in_process.p50_ms << " ms;";
  out << "\n";
  return out.str();
}

}  // namespace egowam::serve
