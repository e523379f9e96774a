// Verbs of the serving area: serve, bench serve.
#include <csignal>
#include <iostream>
#include <pthread.h>

#include "egowam/core/error.h"
#include "egowam/core/log.h"
#include "egowam/serve/bench.h"
#include "egowam/serve/server.h"
#include "verbs.h"

namespace egowam::cli {
namespace {

VerbRegistrar serve_verb("serve", "serve a checkpoint's policy over openpi's websocket protocol (docs/serve.md)",
                         [](CLI::App& app) {
  auto checkpoint = std::make_shared<std::string>();
  auto options = std::make_shared<serve::ServerOptions>();
  auto policy_options = std::make_shared<policy::PolicyOptions>();
  auto max_message_mb = std::make_shared<double>(16);
  add_checkpoint_option(app, *checkpoint, "checkpoint folder (a run's checkpoints/step_N)")->required();
  app.add_option("--host", options->host, "address to bind (127.0.0.1: this machine only; 0.0.0.0: every interface)");
  app.add_option("--port", options->port, "TCP port (0: any free port, printed)");
  app.add_option("--device", policy_options->device, "cpu | cuda | cuda:N");
  app.add_option("--steps", policy_options->steps, "Euler steps per chunk (0: the checkpoint's)");
  app.add_option("--weights", policy_options->weights, "auto (EMA when the checkpoint has it) | raw | ema")
      ->check(CLI::IsMember({"auto", "raw", "ema"}));
  app.add_option("--seed", options->seed, "noise seed every connection starts at (a request's noise_seed restarts it)");
  app.add_option("--api-key", options->api_key, "require 'Authorization: Api-Key KEY' on connect");
  app.add_option("--max-message-mb", *max_message_mb, "largest accepted message (MiB)")->check(CLI::PositiveNumber);
  app.add_option("--max-clients", options->max_clients, "websocket clients served at once (GET /healthz needs no slot)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--max-pending", options->max_pending,
                 "connections still sending their HTTP request at once (beyond it the oldest is closed)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--handshake-timeout", options->handshake_timeout_s,
                 "seconds from connect to a complete HTTP request")->check(CLI::Range(0.001, 3600.0));
  app.add_option("--idle-timeout", options->idle_timeout_s, "seconds a client may send nothing (0: no limit)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--message-timeout", options->message_timeout_s, "seconds for the rest of a message once it began")
      ->check(CLI::Range(0.001, 3600.0));
  app.callback([=] {
    options->max_message_bytes = static_cast<int64_t>(*max_message_mb * 1024 * 1024);
    // SIGINT / SIGTERM end the server: blocked in every thread, waited for here.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    policy::Policy policy = policy::Policy::load(*checkpoint, *policy_options);
    serve::ModelSpec spec = serve::model_spec(policy, *checkpoint, policy_options->steps);
    serve::Server server(std::move(policy), spec, *options);
    std::cout << "serving " << *checkpoint << " on ws://" << options->host << ":" << server.port()
              << " (GET /healthz; Ctrl-C stops)" << std::endl;
    int signal = 0;
    sigwait(&signals, &signal);
    server.stop();
    const auto stats = server.stats();
    log_info("serve: stopped; ", stats.connections, " connections, ", stats.replies, " replies, ", stats.errors,
             " errors");
  });
});

BenchRegistrar serve_bench("serve", "round-trip latency through egowam serve vs in process, requests/s with 1 and N clients",
                           [](CLI::App& app) {
  auto options = std::make_shared<serve::ServeBenchOptions>();
  app.add_option("--presets", options->presets, "model presets (random weights)")->delimiter(',');
  app.add_option("--iters", options->iters, "timed requests per measurement (at most)");
  app.add_option("--budget-s", options->budget_s, "seconds per measurement (at least 10 requests)");
  app.add_option("--clients", options->clients, "concurrent clients of the second throughput figure")
      ->check(CLI::PositiveNumber);
  app.add_option("--steps", options->steps, "Euler steps per chunk (0: the preset's)");
  app.add_option("--bench-threads", options->threads, "intra-op threads for the measurements (0: all cores)");
  app.callback([=] { std::cout << serve::format_serve_bench(serve::run_serve_bench(*options)); });
});

}  // namespace
}  // namespace egowam::cli
