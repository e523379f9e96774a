#pragma once
// `egowam serve`: one policy behind a websocket that speaks openpi's remote-inference protocol
// (serve/protocol.h, docs/serve.md). Each client gets the metadata message on connect, then one
// action reply (or one text-frame error) per observation message. One model: requests from
// every client are queued and run one at a time in arrival order, each with its client's own
// noise stream. An HTTP `GET /healthz` answers 200. Torch- and Boost-free header.
#include <cstdint>
#include <memory>
#include <string>

#include "egowam/policy/policy.h"
#include "egowam/serve/protocol.h"

namespace egowam::serve {

struct ServerOptions {
  /// Address to bind. Default: loopback only.
  std::string host = "127.0.0.1";
  /// Port; 0 picks a free one (Server::port() says which).
  int port = 8000;
  /// Non-empty: a client must send `Authorization: Api-Key <key>` (openpi's header) on connect.
  std::string api_key;
  /// Largest accepted message; a longer one is drained without decoding and answered with an
  /// error. Default: 16 MiB.
  int64_t max_message_bytes = int64_t(16) << 20;
  /// Websocket clients served at once; a further upgrade gets HTTP 503 (GET /healthz does not
  /// need a slot and is always answered).
  int max_clients = 64;
  /// Connections still in their HTTP request (before the upgrade or the /healthz reply) at
  /// once; a new one beyond it closes the oldest, so silent sockets cannot lock the server out.
  int max_pending = 64;
  /// From accept to the end of the HTTP request: a connection that has not sent a complete
  /// request by then is closed. Seconds.
  double handshake_timeout_s = 5.0;
  /// A websocket client that sends nothing for this long is closed (0: never). Seconds.
  double idle_timeout_s = 600.0;
  /// Once a message has begun, the rest of it must arrive within this. Seconds.
  double message_timeout_s = 10.0;
  /// Every connection's noise stream starts at this seed (a request's noise_seed restarts it).
  uint64_t seed = 0;
};

/// Counters since start (for logs and tests).
struct ServerStats {
  int64_t connections = 0;  // websocket connections accepted
  int64_t requests = 0;     // observation messages received
  int64_t replies = 0;      // action replies sent
  int64_t errors = 0;       // error replies sent
  int64_t open = 0;         // connections open now
  int64_t timed_out = 0;    // connections closed at a deadline (handshake, idle, message)
  int64_t evicted = 0;      // pending connections closed to make room for a new one
  int64_t bad_requests = 0; // malformed HTTP requests answered 400
};

class Server {
 public:
  /// Binds and listens (throws egowam::Error naming host:port when it cannot), then accepts on
  /// a background thread. `spec` is what the metadata message says (serve::model_spec).
  Server(policy::Policy policy, ModelSpec spec, const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The bound port.
  int port() const;
  ServerStats stats() const;
  /// Closes the listener and every connection and waits for their threads; idempotent.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egowam::serve
