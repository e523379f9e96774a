#include "egowam/serve/server.h"

#include <sys/socket.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <future>
#include <list>
#include <mutex>
#include <thread>

#include "egowam/core/log.h"
#include "egowam/core/runtime.h"

namespace egowam::serve {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// What the inference thread hands back for one request.
struct Result {
  policy::ActionChunk chunk;
  std::string error;
  double infer_ms = 0;
};

struct Job {
  const policy::Observation* observation = nullptr;
  policy::NoiseStream* noise = nullptr;
  std::promise<Result> done;
};

// One client: its websocket (owned here until the connection is reaped, so that the socket's
// descriptor stays this connection's while stop() may shut it down) and its thread.
struct Connection {
  explicit Connection(tcp::socket socket) : ws(std::move(socket)), fd(ws.next_layer().native_handle()) {}
  websocket::stream<tcp::socket> ws;
  int fd;
  std::thread thread;
  std::atomic<bool> finished{false};
};

void respond(tcp::socket& socket, http::status status, const std::string& body) {
  http::response<http::string_body> res{status, 11};
  res.set(http::field::server, "egowam");
  res.set(http::field::content_type, "text/plain");
  res.keep_alive(false);
  res.body() = body;
  res.prepare_payload();
  beast::error_code ec;
  http::write(socket, res, ec);
  socket.shutdown(tcp::socket::shutdown_both, ec);
}

}  // namespace

struct Server::Impl {
  policy::Policy policy;
  ModelSpec spec;
  ServerOptions options;
  std::string metadata;
  msgpack::DecodeLimits limits;

  asio::io_context ioc;
  tcp::acceptor acceptor{ioc};
  int port = 0;
  std::atomic<bool> stopping{false};
  std::thread accept_thread, infer_thread;

  std::mutex connections_mutex;
  std::list<Connection> connections;

  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<Job*> queue;
  bool infer_stop = false;

  mutable std::mutex stats_mutex;
  ServerStats stats;

  Impl(policy::Policy p, ModelSpec s, const ServerOptions& o) : policy(std::move(p)), spec(std::move(s)), options(o) {}

  void count(int64_t ServerStats::*field, int64_t delta = 1) {
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.*field += delta;
  }

  // The one thread that runs the model: requests in arrival order.
  void infer_loop() {
    while (true) {
      Job* job = nullptr;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_cv.wait(lock, [&] { return infer_stop || !queue.empty(); });
        if (queue.empty()) return;
        job = queue.front();
        queue.pop_front();
      }
      Result r;
      const auto start = Clock::now();
      try {
        r.chunk = policy.act(*job->observation, *job->noise);
      } catch (const std::exception& e) {
        std::string message = e.what();
        r.error = "inference failed: " + message.substr(0, message.find('\n'));
      }
      r.infer_ms = ms_since(start);
      job->done.set_value(std::move(r));
    }
  }

  Result infer(const policy::Observation& observation, policy::NoiseStream& noise) {
    Job job;
    job.observation = &observation;
    job.noise = &noise;
    auto result = job.done.get_future();
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      queue.push_back(&job);
    }
    queue_cv.notify_one();
    return result.get();
  }

  void accept_loop() {
    while (!stopping) {
      tcp::socket socket(ioc);
      beast::error_code ec;
      acceptor.accept(socket, ec);
      if (stopping) break;
      if (ec) {
        log_warn("serve: accept: ", ec.message());
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      std::lock_guard<std::mutex> lock(connections_mutex);
      reap();
      if (static_cast<int>(connections.size()) >= options.max_clients) {
        respond(socket, http::status::service_unavailable,
                "egowam serve: " + std::to_string(options.max_clients) + " clients connected already\n");
        continue;
      }
      Connection& c = connections.emplace_back(std::move(socket));
      c.thread = std::thread([this, &c] {
        serve(c);
        c.finished = true;
      });
    }
  }

  // Joins and frees connections whose thread has ended; connections_mutex held.
  void reap() {
    for (auto it = connections.begin(); it != connections.end();) {
      if (it->finished) {
        it->thread.join();
        it = connections.erase(it);
      } else {
        ++it;
      }
    }
  }

  // Reads one message; a message over the limit is drained without keeping it (`too_big`), and
  // a client that sends far more than the limit is closed.
  void read_message(websocket::stream<tcp::socket>& ws, std::string& message, bool& too_big, uint64_t& size) {
    message.clear();
    too_big = false;
    size = 0;
    const uint64_t limit = static_cast<uint64_t>(options.max_message_bytes);
    beast::flat_buffer frame;
    do {
      frame.clear();
      const size_t n = ws.read_some(frame, 1 << 16);
      size += n;
      if (size > limit) {
        if (!too_big) std::string().swap(message);
        too_big = true;
        if (size > 16 * limit) {
          ws.close(websocket::close_reason(websocket::close_code::too_big, "message far over the size limit"));
          throw beast::system_error(websocket::error::closed);
        }
      } else {
        message.append(static_cast<const char*>(frame.data().data()), frame.size());
      }
    } while (!ws.is_message_done());
  }

  void serve(Connection& c) {
    auto& ws = c.ws;
    tcp::socket& socket = ws.next_layer();
    try {
      // The HTTP request: a websocket upgrade, or GET /healthz.
      beast::flat_buffer buffer;
      http::request_parser<http::empty_body> parser;
      parser.header_limit(16 * 1024);
      http::read(socket, buffer, parser);
      const auto& req = parser.get();
      if (!websocket::is_upgrade(req)) {
        if (req.method() == http::verb::get && req.target() == "/healthz") {
          respond(socket, http::status::ok, "OK\n");
        } else {
          respond(socket, http::status::not_found,
                  "egowam serve: a websocket policy server (openpi protocol); GET /healthz for health\n");
        }
        return;
      }
      if (!options.api_key.empty() && req[http::field::authorization] != "Api-Key " + options.api_key) {
        respond(socket, http::status::unauthorized, "egowam serve: missing or wrong api key\n");
        return;
      }
      ws.read_message_max(0);  // sizes are checked by read_message
      ws.set_option(websocket::stream_base::decorator(
          [](websocket::response_type& res) { res.set(http::field::server, "egowam"); }));
      ws.accept(req);
      count(&ServerStats::connections);
      count(&ServerStats::open);
      struct Close {
        Impl* impl;
        ~Close() { impl->count(&ServerStats::open, -1); }
      } close{this};
      ws.binary(true);
      ws.write(asio::buffer(metadata));

      policy::NoiseStream noise(options.seed);
      double prev_total_ms = -1;
      std::string message;
      Request request;
      while (true) {
        bool too_big = false;
        uint64_t size = 0;
        read_message(ws, message, too_big, size);
        const auto start = Clock::now();
        count(&ServerStats::requests);
        std::string reply;
        bool error = false;
        try {
          if (too_big) {
            throw RequestError(detail::concat("message of ", size, " bytes is over the limit of ",
                                              options.max_message_bytes, " bytes; refused before decoding"));
          }
          if (ws.got_text()) throw RequestError("expected a binary msgpack message, got a text frame");
          parse_request(message, spec, limits, request);
          if (request.noise_seed) noise.reseed(*request.noise_seed);
          Result r = infer(request.observation, noise);
          if (!r.error.empty()) throw RequestError(r.error);
          ServerTiming timing;
          timing.infer_ms = r.infer_ms;
          timing.prev_total_ms = prev_total_ms;
          timing.total_ms = ms_since(start);
          reply = action_reply(r.chunk, timing);
        } catch (const std::exception& e) {
          reply = std::string("egowam serve: error: ") + e.what();
          error = true;
        }
        count(error ? &ServerStats::errors : &ServerStats::replies);
        ws.text(error);
        ws.write(asio::buffer(reply));
        prev_total_ms = ms_since(start);
      }
    } catch (const beast::system_error& e) {
      // The client closed or dropped the connection, or stop() shut it down.
      if (e.code() != websocket::error::closed && e.code() != asio::error::eof && !stopping)
        log_debug("serve: connection ended: ", e.code().message());
    } catch (const std::exception& e) {
      log_warn("serve: connection ended: ", e.what());
    }
  }
};

Server::Server(policy::Policy policy, ModelSpec spec, const ServerOptions& options)
    : impl_(std::make_unique<Impl>(std::move(policy), std::move(spec), options)) {
  auto& s = *impl_;
  check(options.max_message_bytes > 0, "serve: max message size must be positive, got ", options.max_message_bytes);
  s.spec.max_message_bytes = options.max_message_bytes;
  s.metadata = metadata_message(s.spec);
  beast::error_code ec;
  const auto address = asio::ip::make_address(options.host, ec);
  check(!ec, "serve: --host '", options.host, "' is not an IP address (", ec.message(), ")");
  check(options.port >= 0 && options.port <= 65535, "serve: --port ", options.port, " is not a TCP port");
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(options.port));
  s.acceptor.open(endpoint.protocol(), ec);
  if (!ec) s.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(endpoint, ec);
  if (!ec) s.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  check(!ec, "serve: cannot listen on ", options.host, ":", options.port, ": ", ec.message());
  s.port = s.acceptor.local_endpoint().port();
  // OpenMP's thread count is per thread: the inference thread takes this thread's (--threads).
  const int threads = runtime_threads();
  s.infer_thread = std::thread([&s, threads] {
    configure_runtime(threads);
    s.infer_loop();
  });
  s.accept_thread = std::thread([&s] { s.accept_loop(); });
}

Server::~Server() { stop(); }

int Server::port() const { return impl_->port; }

ServerStats Server::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats;
}

void Server::stop() {
  auto& s = *impl_;
  if (s.stopping.exchange(true)) return;
  // A blocked accept() returns once the listening socket is shut down.
  ::shutdown(s.acceptor.native_handle(), SHUT_RDWR);
  if (s.accept_thread.joinable()) s.accept_thread.join();
  {
    std::lock_guard<std::mutex> lock(s.connections_mutex);
    for (auto& c : s.connections) ::shutdown(c.fd, SHUT_RDWR);
    for (auto& c : s.connections) c.thread.join();
    s.connections.clear();
  }
  {
    std::lock_guard<std::mutex> lock(s.queue_mutex);
    s.infer_stop = true;
  }
  s.queue_cv.notify_all();
  if (s.infer_thread.joinable()) s.infer_thread.join();
  beast::error_code ec;
  s.acceptor.close(ec);
}

}  // namespace egowam::serve
