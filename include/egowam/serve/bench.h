#pragma once
// `egowam bench serve`: round-trip latency through `egowam serve` on loopback against the same
// policy in process, and requests/s with 1 and N concurrent clients, for model presets with
// random weights (latency does not depend on the weights' values). Torch-free header.
#include <cstdint>
#include <string>
#include <vector>

namespace egowam::serve {

struct ServeBenchOptions {
  std::vector<std::string> presets = {"sim-small", "paper"};
  /// Timed requests per latency measurement (fewer when `budget_s` runs out first).
  int iters = 200;
  /// Seconds each measurement may take at most; at least 10 requests are timed.
  double budget_s = 20;
  /// Concurrent clients of the second throughput measurement.
  int clients = 4;
  /// Intra-op threads (0: all cores).
  int threads = 0;
  /// Euler steps per chunk (0: the preset's).
  int64_t steps = 0;
};

struct LatencyStats {
  int64_t count = 0;
  double p50_ms = 0, p99_ms = 0, mean_ms = 0;
};

struct ServeBenchRow {
  std::string preset;
  int64_t parameters = 0, chunk_k = 0, action_dim = 0, image_size = 0, euler_steps = 0;
  int64_t request_bytes = 0, reply_bytes = 0;
  LatencyStats in_process;   // Policy::act
  LatencyStats round_trip;   // client send -> reply decoded, one client
  LatencyStats server_infer; // the server's infer_ms of the same requests
  LatencyStats overhead;     // per request: round trip - server infer_ms
  double rps_1 = 0, rps_n = 0;
  LatencyStats round_trip_n; // per request latency with `clients` clients
};

struct ServeBenchResult {
  int threads = 0, clients = 0;
  std::vector<ServeBenchRow> rows;
};

ServeBenchResult run_serve_bench(const ServeBenchOptions& options);
/// A Markdown table of the result.
std::string format_serve_bench(const ServeBenchResult& result);

}  // namespace egowam::serve
