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

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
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
// descriptor stays this connection's while stop() or the watchdog may shut it down) and its
// thread. The reads are synchronous; a deadline is enforced by the watchdog thread, which
// shuts the socket down once `deadline_ns` has passed, so the blocked read returns.
struct Connection {
  explicit Connection(tcp::socket socket) : ws(std::move(socket)), fd(ws.next_layer().native_handle()) {}
  websocket::stream<tcp::socket> ws;
  int fd;
  std::thread thread;
  std::atomic<bool> finished{false};
  std::atomic<bool> requested{false};  // its HTTP request is read: no longer pending
  std::atomic<bool> closing{false};    // shut down at a deadline or evicted
  std::atomic<int64_t> deadline_ns{0};  // steady clock; 0: none

  void set_deadline(double seconds) {
    deadline_ns = seconds > 0 ? now_ns() + static_cast<int64_t>(seconds * 1e9) : 0;
  }
};

// Whether `ec` says the HTTP request itself was malformed (rather than cut off or shut down).
bool malformed_request(const beast::error_code& ec) {
  return ec.category() == beast::http::make_error_code(http::error::bad_method).category() &&
         ec != http::error::end_of_stream && ec != http::error::partial_message;
}

// A plain-text reply that closes the connection; `ec` says how writing it went.
void write_reply(tcp::socket& socket, http::status status, const std::string& body, beast::error_code& ec) {
  http::response<http::string_body> res{status, 11};
  res.set(http::field::server, "egowam");
  res.set(http::field::content_type, "text/plain");
  res.keep_alive(false);
  res.body() = body;
  res.prepare_payload();
  http::write(socket, res, ec);
}

void respond(tcp::socket& socket, http::status status, const std::string& body) {
  beast::error_code ec;
  write_reply(socket, status, body, ec);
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
  std::thread accept_thread, infer_thread, watchdog_thread;

  std::mutex connections_mutex;
  std::condition_variable watchdog_cv;
  std::list<Connection> connections;
  std::atomic<int> websockets{0};  // upgraded connections: the slots of max_clients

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
      // Connections still sending their HTTP request have a budget of their own: beyond it the
      // oldest is closed, so a flood of silent sockets delays a new request by nothing.
      int pending = 0;
      Connection* oldest = nullptr;
      for (auto& c : connections)
        if (!c.requested && !c.finished && !c.closing) {
          if (!oldest) oldest = &c;
          ++pending;
        }
      if (pending >= options.max_pending && oldest) {
        oldest->closing = true;
        count(&ServerStats::evicted);  // before the peer can see the close
        ::shutdown(oldest->fd, SHUT_RDWR);
      }
      Connection& c = connections.emplace_back(std::move(socket));
      c.set_deadline(options.handshake_timeout_s);
      c.thread = std::thread([this, &c] {
        serve(c);
        // The peer sees the end now, not when the connection is reaped.
        ::shutdown(c.fd, SHUT_RDWR);
        c.finished = true;
      });
    }
  }

  // Closes connections past their deadline and frees finished ones, every 50 ms.
  void watchdog_loop() {
    std::unique_lock<std::mutex> lock(connections_mutex);
    while (!stopping) {
      watchdog_cv.wait_for(lock, std::chrono::milliseconds(50));
      if (stopping) break;
      const int64_t now = now_ns();
      for (auto& c : connections) {
        const int64_t deadline = c.deadline_ns;
        if (deadline != 0 && now >= deadline && !c.finished && !c.closing.exchange(true)) {
          count(&ServerStats::timed_out);  // before the peer can see the close
          ::shutdown(c.fd, SHUT_RDWR);
        }
      }
      reap();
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
  void read_message(Connection& c, std::string& message, bool& too_big, uint64_t& size) {
    auto& ws = c.ws;
    message.clear();
    too_big = false;
    size = 0;
    const uint64_t limit = static_cast<uint64_t>(options.max_message_bytes);
    beast::flat_buffer frame;
    bool first = true;
    do {
      frame.clear();
      const size_t n = ws.read_some(frame, 1 << 16);
      if (first) c.set_deadline(options.message_timeout_s);  // the rest of it
      first = false;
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

  // Answers a request the server did not read to its end, then reads and drops what the
  // client still sends (up to 1 MiB, 1 s) before closing, so the reply is not lost to a reset.
  void respond_and_drain(Connection& c, http::status status, const std::string& body) {
    tcp::socket& socket = c.ws.next_layer();
    beast::error_code ec;
    write_reply(socket, status, body, ec);
    socket.shutdown(tcp::socket::shutdown_send, ec);
    c.set_deadline(1.0);
    char scratch[16384];
    for (size_t drained = 0; !ec && drained < (size_t(1) << 20);) drained += socket.read_some(asio::buffer(scratch), ec);
  }

  void serve(Connection& c) {
    auto& ws = c.ws;
    tcp::socket& socket = ws.next_layer();
    try {
      // The HTTP request: a websocket upgrade, or GET /healthz, within the handshake deadline.
      beast::flat_buffer buffer;
      http::request_parser<http::empty_body> parser;
      parser.header_limit(16 * 1024);
      beast::error_code ec;
      http::read(socket, buffer, parser, ec);
      c.requested = true;
      if (ec) {
        if (!c.closing && malformed_request(ec)) {
          count(&ServerStats::bad_requests);
          respond_and_drain(c, http::status::bad_request, "egowam serve: bad HTTP request: " + ec.message() + "\n");
        }
        return;
      }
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
      // A slot of max_clients, held while the websocket is open.
      int open_now = websockets.load();
      do {
        if (open_now >= options.max_clients) {
          respond(socket, http::status::service_unavailable,
                  "egowam serve: " + std::to_string(options.max_clients) + " clients connected already\n");
          return;
        }
      } while (!websockets.compare_exchange_weak(open_now, open_now + 1));
      struct Slot {
        std::atomic<int>& open;
        ~Slot() { --open; }
      } slot{websockets};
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
        c.set_deadline(options.idle_timeout_s);
        read_message(c, message, too_big, size);
        c.set_deadline(0);  // no deadline on our own inference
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
      // The client closed or dropped the connection, a deadline passed, or stop() shut it down.
      if (c.closing) log_debug("serve: connection closed at its deadline");
      else if (e.code() != websocket::error::closed && e.code() != asio::error::eof && !stopping)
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
  check(options.max_clients > 0 && options.max_pending > 0, "serve: max clients (", options.max_clients,
        ") and max pending connections (", options.max_pending, ") must be positive");
  check(options.handshake_timeout_s > 0 && options.message_timeout_s > 0 && options.idle_timeout_s >= 0,
        "serve: the handshake (", options.handshake_timeout_s, " s) and message (", options.message_timeout_s,
        " s) timeouts must be positive and the idle timeout (", options.idle_timeout_s, " s) at least 0");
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
  s.watchdog_thread = std::thread([&s] { s.watchdog_loop(); });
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
  s.watchdog_cv.notify_all();
  if (s.watchdog_thread.joinable()) s.watchdog_thread.join();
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
