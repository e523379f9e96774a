#include "egowam/serve/server.h"

#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"
#include "egowam/serve/client.h"
#include "egowam/run/provenance.h"
#include "fixture.h"

namespace egowam::serve {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using testing::expect_same_chunk;
using testing::TestObservation;

std::string url(const Server& server) { return "ws://127.0.0.1:" + std::to_string(server.port()); }

std::vector<float> read_floats(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<float> out;
  float f;
  while (in.read(reinterpret_cast<char*>(&f), sizeof f)) out.push_back(f);
  return out;
}

void write_bytes(const std::string& path, const void* data, size_t size) {
  std::ofstream out(path, std::ios::binary);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

// An HTTP GET on the server's port: status and body.
std::pair<int, std::string> http_get(int port, const std::string& target) {
  asio::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
  http::request<http::empty_body> req{http::verb::get, target, 11};
  req.set(http::field::host, "127.0.0.1");
  http::write(socket, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(socket, buffer, res);
  return {static_cast<int>(res.result_int()), res.body()};
}

// A TCP connection the test drives byte by byte. Its reads give up after 20 s, so a server
// that never answers or never closes fails the test instead of hanging it.
class RawConnection {
 public:
  explicit RawConnection(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0) << std::strerror(errno);
    timeval timeout{20, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  }
  ~RawConnection() { ::close(fd_); }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  void send_all(const std::string& data) {
    for (size_t sent = 0; sent < data.size();) {
      const ssize_t n = ::send(fd_, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      ASSERT_GT(n, 0) << std::strerror(errno);
      sent += static_cast<size_t>(n);
    }
  }
  /// What the server sends until it closes, and whether it closed (false: 20 s passed first).
  std::pair<std::string, bool> read_to_end() {
    std::string out;
    char buf[4096];
    while (true) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n > 0) out.append(buf, static_cast<size_t>(n));
      else if (n == 0) return {out, true};
      else if (errno == EINTR) continue;
      else return {out, errno != EAGAIN && errno != EWOULDBLOCK};
    }
  }

 private:
  int fd_;
};

using ServerTest = testing::ServeTest;

// The metadata describes the checkpoint, and a chunk through the server is the in-process
// Policy's chunk for the same observation and noise seed.
TEST_F(ServerTest, MetadataAndChunkEqualInProcess) {
  auto server = testing::start_server(dir_);
  Client client = Client::connect(url(*server));
  const ModelSpec& md = client.metadata();
  EXPECT_EQ(md.checkpoint, dir_);
  EXPECT_EQ(md.image_height, 32);
  EXPECT_EQ(md.image_width, 32);
  EXPECT_EQ(md.action_dim, 14);
  EXPECT_EQ(md.rotation, "ypr");
  EXPECT_EQ(md.embodiment("robot").wrist_cameras, 2);
  EXPECT_EQ(md.embodiment("robot").proprio_dim, 14);
  EXPECT_DOUBLE_EQ(md.embodiment("robot").horizon_s, 1.5);
  EXPECT_FALSE(md.normalizer_hash.empty());
  EXPECT_EQ(md.checkpoint_fingerprint, run::checkpoint_fingerprint(dir_));

  TestObservation o;
  const auto expected = in_process(o.obs, 42, 2);
  ServerTiming timing;
  expect_same_chunk(client.act(o.obs, 42, &timing), expected[0]);
  EXPECT_GT(timing.infer_ms, 0);
  EXPECT_GE(timing.total_ms, timing.infer_ms);
  EXPECT_LT(timing.prev_total_ms, 0);  // the first request of the connection
  // Without a noise_seed the connection's stream continues, as Policy::act's does.
  expect_same_chunk(client.act(o.obs, std::nullopt, &timing), expected[1]);
  EXPECT_GT(timing.prev_total_ms, 0);
  // A different seed gives a different chunk.
  const auto other = client.act(o.obs, 43);
  EXPECT_NE(other.values, expected[0].values);
}

// python/egowam_client.py: metadata, a chunk equal to in process, an error naming the key and
// expected shape for each malformed message, and the same chunk after them.
TEST_F(ServerTest, PythonClient) {
  ServerOptions options;
  options.max_message_bytes = 256 * 1024;
  auto server = testing::start_server(dir_, options);
  TestObservation o;
  std::vector<uint8_t> ego_small(48 * 40 * 3);
  for (size_t i = 0; i < ego_small.size(); ++i) ego_small[i] = static_cast<uint8_t>((i * 5) % 249);
  const std::string folder = fs::join(dir_, "python");
  fs::ensure_dir(folder);
  write_bytes(fs::join(folder, "ego.u8"), o.ego.data(), o.ego.size());
  write_bytes(fs::join(folder, "wrist.u8"), o.wrist.data(), o.wrist.size());
  write_bytes(fs::join(folder, "ego_small.u8"), ego_small.data(), ego_small.size());
  write_bytes(fs::join(folder, "proprio.f32"), o.obs.proprio.data(), o.obs.proprio.size() * sizeof(float));

  const std::string command = "/usr/bin/python3 " EGOWAM_SOURCE_DIR "/tests/serve/client_check.py " +
                              std::to_string(server->port()) + " " + folder;
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const auto results = nlohmann::json::parse(fs::read_text(fs::join(folder, "results.json")));

  EXPECT_EQ(results["metadata"]["model"], "egowam");
  EXPECT_EQ(results["metadata"]["chunk_k"], 10);
  EXPECT_EQ(results["metadata"]["action_layout"].size(), 14u);
  EXPECT_EQ(results["metadata"]["action_layout"][3], "left_yaw");
  EXPECT_EQ(results["actions_dtype"], "<f4");
  EXPECT_EQ(results["actions_shape"], nlohmann::json::array({10, 14}));
  EXPECT_EQ(results["server_timing"], nlohmann::json::array({"infer_ms", "total_ms"}));

  const auto expected = in_process(o.obs, 1234)[0];
  EXPECT_EQ(read_floats(fs::join(folder, "actions.f32")), expected.values);
  EXPECT_EQ(read_floats(fs::join(folder, "actions_again.f32")), expected.values);
  policy::Observation resized = o.obs;
  resized.ego = {ego_small.data(), 48, 40};
  EXPECT_EQ(read_floats(fs::join(folder, "actions_resized.f32")), in_process(resized, 1234)[0].values);

  // Each malformed message: an error naming the key and what was expected.
  const std::map<std::string, std::vector<std::string>> expected_errors = {
      {"missing_proprio", {"observation/proprio: missing", "float32 [14]"}},
      {"missing_ego", {"observation/ego: missing", "uint8 [32, 32, 3]"}},
      {"proprio_shape", {"observation/proprio", "float32 [14]", "got float32 [7]"}},
      {"proprio_dtype", {"observation/proprio", "float32 [14]", "got <i4 [14]"}},
      {"proprio_nan", {"observation/proprio[3]", "not a finite"}},
      {"ego_size", {"observation/ego", "uint8 [32, 32, 3]", "got uint8 [48, 40, 3]", "resize"}},
      {"ego_dtype", {"observation/ego", "uint8 [32, 32, 3]", "got float32 [32, 32, 3]"}},
      {"wrist_missing", {"observation/wrist_right: missing", "uint8 [32, 32, 3]"}},
      {"embodiment", {"embodiment", "'octopus'", "robot"}},
      {"noise_seed", {"noise_seed", "integer"}},
      {"proprio_plain_list", {"observation/proprio", "NumPy array", "float32 [14]"}},
      {"not_msgpack", {"not msgpack", "0xc1"}},
      {"truncated", {"not msgpack", "truncated"}},
      {"not_a_map", {"msgpack map", "array"}},
      {"text_frame", {"binary msgpack", "text frame"}},
      {"oversized", {"over the limit of 262144 bytes", "refused before decoding"}},
  };
  ASSERT_EQ(results["errors"].size(), expected_errors.size());
  for (const auto& [name, parts] : expected_errors) {
    ASSERT_TRUE(results["errors"].contains(name)) << name;
    ASSERT_TRUE(results["errors"][name].is_string()) << name << ": no error reply";
    const std::string message = results["errors"][name];
    for (const auto& part : parts) EXPECT_NE(message.find(part), std::string::npos) << name << ": " << message;
  }
  const auto stats = server->stats();
  EXPECT_EQ(stats.errors, static_cast<int64_t>(expected_errors.size()));
  EXPECT_EQ(stats.replies, 3);
}

// Four clients at once, each with its own seed and three requests: each gets the chunks its
// seed gives in process, whatever the interleaving.
TEST_F(ServerTest, FourConcurrentClientsGetTheirOwnChunks) {
  auto server = testing::start_server(dir_);
  constexpr int kClients = 4, kRequests = 3;
  std::vector<std::unique_ptr<TestObservation>> observations;
  std::vector<std::vector<policy::ActionChunk>> expected, got(kClients);
  for (int c = 0; c < kClients; ++c) {
    observations.push_back(std::make_unique<TestObservation>(32, 14, static_cast<uint8_t>(c)));
    expected.push_back(in_process(observations.back()->obs, 100 + c, kRequests));
  }
  std::vector<std::thread> threads;
  std::vector<std::string> errors(kClients);
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      try {
        Client client = Client::connect(url(*server));
        for (int i = 0; i < kRequests; ++i)
          got[c].push_back(client.act(observations[c]->obs, i == 0 ? std::optional<uint64_t>(100 + c) : std::nullopt));
      } catch (const std::exception& e) {
        errors[c] = e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int c = 0; c < kClients; ++c) {
    ASSERT_EQ(errors[c], "") << "client " << c;
    ASSERT_EQ(got[c].size(), static_cast<size_t>(kRequests));
    for (int i = 0; i < kRequests; ++i) expect_same_chunk(got[c][i], expected[c][i]);
  }
}

// A client that sends a request and drops the connection before the reply does not disturb a
// client in the middle of its requests, and the server goes on serving.
TEST_F(ServerTest, ClientDisconnectingMidRequestDoesNotDisturbOthers) {
  auto server = testing::start_server(dir_);
  TestObservation o;
  const auto expected = in_process(o.obs, 5, 6);
  std::vector<policy::ActionChunk> got;
  std::string error;
  std::thread steady([&] {
    try {
      Client client = Client::connect(url(*server));
      for (int i = 0; i < 6; ++i) got.push_back(client.act(o.obs, i == 0 ? std::optional<uint64_t>(5) : std::nullopt));
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  const std::string message = request_message(o.obs, 9);
  for (int i = 0; i < 5; ++i) {
    asio::io_context ioc;
    websocket::stream<tcp::socket> ws(ioc);
    ws.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(server->port())));
    ws.handshake("127.0.0.1", "/");
    beast::flat_buffer metadata;
    ws.read(metadata);
    ws.binary(true);
    ws.write(asio::buffer(message));
    if (i % 2 == 0) {
      // Half a message, then gone.
      ws.write_some(false, asio::buffer(message.data(), message.size() / 2));
    }
    ws.next_layer().close();  // no close handshake, no read of the reply
  }
  steady.join();
  ASSERT_EQ(error, "");
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) expect_same_chunk(got[i], expected[i]);
  Client after = Client::connect(url(*server));
  expect_same_chunk(after.act(o.obs, 5), expected[0]);
}

TEST_F(ServerTest, HealthzAnswers200) {
  auto server = testing::start_server(dir_);
  const auto [status, body] = http_get(server->port(), "/healthz");
  EXPECT_EQ(status, 200);
  EXPECT_EQ(body, "OK\n");
  EXPECT_EQ(http_get(server->port(), "/other").first, 404);
}

// Issue 46 item 3: 64 sockets that sent nothing held every slot, and /healthz and clients got
// 503 until they closed. Now connections still in their HTTP request have a budget of their
// own, and a new one beyond it closes the oldest: /healthz and a real client get in at once.
TEST_F(ServerTest, SilentConnectionsDoNotLockOutHealthzOrAClient) {
  ServerOptions options;
  options.max_pending = 4;
  options.max_clients = 4;
  options.handshake_timeout_s = 60;  // eviction, not the deadline, makes room here
  auto server = testing::start_server(dir_, options);
  std::vector<std::unique_ptr<RawConnection>> silent;
  for (int i = 0; i < 10; ++i) silent.push_back(std::make_unique<RawConnection>(server->port()));
  for (int i = 0; i < 2000 && server->stats().evicted < 6; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server->stats().evicted, 6);  // the 5th to 10th each closed the oldest
  const auto [data, closed] = silent.front()->read_to_end();
  EXPECT_TRUE(closed) << "the oldest silent socket is still open";
  EXPECT_TRUE(data.empty());
  EXPECT_EQ(http_get(server->port(), "/healthz").first, 200);
  TestObservation o;
  Client client = Client::connect(url(*server));
  expect_same_chunk(client.act(o.obs, 1), in_process(o.obs, 1)[0]);
  EXPECT_EQ(server->stats().timed_out, 0);
}

TEST_F(ServerTest, ASilentConnectionIsClosedAtTheHandshakeDeadline) {
  ServerOptions options;
  options.handshake_timeout_s = 0.2;
  auto server = testing::start_server(dir_, options);
  RawConnection silent(server->port());
  const auto [data, closed] = silent.read_to_end();
  EXPECT_TRUE(closed) << "still open 20 s after a 0.2 s handshake deadline";
  EXPECT_TRUE(data.empty());
  EXPECT_EQ(server->stats().timed_out, 1);
  // A request that trickles in but is still incomplete at the deadline is closed too.
  RawConnection slow(server->port());
  slow.send_all("GET /healthz HTTP/1.1\r\n");
  EXPECT_TRUE(slow.read_to_end().second);
  EXPECT_EQ(server->stats().timed_out, 2);
}

// A slot is a websocket client's: with every slot taken, /healthz still answers 200, a further
// client gets 503 and the one connected is served on.
TEST_F(ServerTest, HealthzIsAnsweredWhileEveryClientSlotIsTaken) {
  ServerOptions options;
  options.max_clients = 1;
  auto server = testing::start_server(dir_, options);
  Client first = Client::connect(url(*server));
  EXPECT_EQ(http_get(server->port(), "/healthz").first, 200);
  EXPECT_THROW(Client::connect(url(*server)), Error);
  TestObservation o;
  expect_same_chunk(first.act(o.obs, 1), in_process(o.obs, 1)[0]);
  EXPECT_EQ(server->stats().connections, 1);
}

// Garbage, a 100 KB header and a TLS hello sent to the plain port: each answered 400 and
// closed at once (they used to get neither until another client connected).
TEST_F(ServerTest, MalformedRequestsAreAnswered400AndClosedAtOnce) {
  auto server = testing::start_server(dir_);
  const std::vector<std::string> requests = {
      "garbage\r\n\r\n",
      "GET /healthz HTTP/1.1\r\nX-Big: " + std::string(100000, 'a') + "\r\n\r\n",
      std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11),
  };
  for (const auto& request : requests) {
    RawConnection raw(server->port());
    raw.send_all(request);
    const auto [reply, closed] = raw.read_to_end();
    EXPECT_TRUE(closed) << "not closed: " << request.substr(0, 20);
    EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply.substr(0, 200);
  }
  EXPECT_EQ(server->stats().bad_requests, 3);
  EXPECT_EQ(http_get(server->port(), "/healthz").first, 200);
}

// A websocket client silent past --idle-timeout is closed; one that keeps sending is not.
TEST_F(ServerTest, AClientThatSendsNothingIsClosedAtTheIdleTimeout) {
  ServerOptions options;
  options.idle_timeout_s = 0.5;
  auto server = testing::start_server(dir_, options);
  TestObservation o;
  Client busy = Client::connect(url(*server));
  Client idle = Client::connect(url(*server));
  for (int i = 0; i < 20; ++i) {  // >= 1 s of requests 50 ms apart
    busy.act(o.obs, 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_THROW(idle.act(o.obs, 1), Error);
  expect_same_chunk(busy.act(o.obs, 1), in_process(o.obs, 1)[0]);
  EXPECT_EQ(server->stats().timed_out, 1);
}

TEST_F(ServerTest, ApiKeyIsCheckedOnConnect) {
  ServerOptions options;
  options.api_key = "s3cret";
  auto server = testing::start_server(dir_, options);
  EXPECT_THROW(Client::connect(url(*server)), Error);
  EXPECT_THROW(Client::connect(url(*server), "wrong"), Error);
  TestObservation o;
  Client client = Client::connect(url(*server), "s3cret");
  expect_same_chunk(client.act(o.obs, 1), in_process(o.obs, 1)[0]);
  EXPECT_EQ(server->stats().connections, 1);
}

TEST_F(ServerTest, BindsLoopbackAndRefusesABadHost) {
  ServerOptions options;
  options.host = "not-an-address";
  policy::Policy policy = policy::Policy::load(dir_);
  ModelSpec spec = model_spec(policy, dir_, 0);
  try {
    Server server(std::move(policy), spec, options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not-an-address"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ServerOptions().host, "127.0.0.1");
}

// The `egowam serve` verb: prints its address, serves, and exits 0 on SIGTERM; a bad
// checkpoint is one error line and exit code 1.
TEST_F(ServerTest, ServeVerbServesUntilSigterm) {
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::close(out[0]);
    ::execl(EGOWAM_CLI, EGOWAM_CLI, "--threads", "1", "serve", "--checkpoint", dir_.c_str(), "--port", "0",
            static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  ::close(out[1]);
  FILE* stdout_of_server = ::fdopen(out[0], "r");
  char line[4096] = {0};
  ASSERT_NE(std::fgets(line, sizeof line, stdout_of_server), nullptr);
  const std::string text = line;
  const size_t at = text.find("ws://127.0.0.1:");
  ASSERT_NE(at, std::string::npos) << text;
  const int port = std::stoi(text.substr(at + 15));
  {
    TestObservation o;
    Client client = Client::connect("ws://127.0.0.1:" + std::to_string(port));
    expect_same_chunk(client.act(o.obs, 11), in_process(o.obs, 11)[0]);
    EXPECT_EQ(http_get(port, "/healthz").first, 200);
  }
  ::kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::fclose(stdout_of_server);

  const std::string bad = std::string(EGOWAM_CLI) + " serve --checkpoint " + dir_ + "/missing 2>&1";
  FILE* p = ::popen(bad.c_str(), "r");
  std::string all;
  while (std::fgets(line, sizeof line, p)) all += line;
  const int rc = ::pclose(p);
  EXPECT_EQ(WEXITSTATUS(rc), 1) << all;
  EXPECT_EQ(all.rfind("egowam: error: ", 0), 0u) << all;
  EXPECT_NE(all.find(dir_ + "/missing"), std::string::npos) << all;
  EXPECT_EQ(std::count(all.begin(), all.end(), '\n'), 1) << all;
}

}  // namespace
}  // namespace egowam::serve
