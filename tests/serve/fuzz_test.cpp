// Random and mutated messages against a live server: every one gets a reply (an error, or a
// well-formed chunk), good requests between them keep their exact answers (also on a fresh
// connection), and the process's memory stays bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "egowam/serve/client.h"
#include "egowam/serve/msgpack.h"
#include "fixture.h"

namespace egowam::serve {
namespace {

using testing::TestObservation;

int64_t resident_bytes() {
  std::ifstream in("/proc/self/statm");
  int64_t size = 0, resident = 0;
  in >> size >> resident;
  return resident * 4096;
}

// A random msgpack value, biased towards the server's key names and array maps.
void random_value(std::mt19937& rng, msgpack::Writer& w, int depth) {
  static const char* kKeys[] = {"observation/ego", "observation/proprio", "observation/wrist_left",
                                "observation/wrist_right", "embodiment", "noise_seed", "resize", "__ndarray__",
                                "data", "dtype", "shape", "__npgeneric__", "robot", "<f4", "|u1", "float64"};
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  const int kind = depth > 4 ? pick(6) : pick(9);
  switch (kind) {
    case 0: w.nil(); break;
    case 1: w.boolean(pick(2)); break;
    case 2: w.integer(static_cast<int64_t>(rng()) - (int64_t(1) << 31) * pick(3)); break;
    case 3: w.float64(pick(4) == 0 ? NAN : static_cast<double>(rng()) / 1e3); break;
    case 4: w.str(kKeys[pick(16)]); break;
    case 5: {
      std::string bytes(static_cast<size_t>(pick(600)), '\0');
      for (auto& c : bytes) c = static_cast<char>(rng());
      w.bin(bytes);
      break;
    }
    case 6: {
      const int n = pick(5);
      w.array(static_cast<uint32_t>(n));
      for (int i = 0; i < n; ++i) random_value(rng, w, depth + 1);
      break;
    }
    default: {
      const int n = pick(7);
      w.map(static_cast<uint32_t>(n));
      for (int i = 0; i < n; ++i) {
        w.str(kKeys[pick(16)]);
        random_value(rng, w, depth + 1);
      }
    }
  }
}

using ServeFuzzTest = testing::ServeTest;

TEST_F(ServeFuzzTest, ThousandsOfBadMessagesNeitherCrashNorLeak) {
  ServerOptions options;
  options.max_message_bytes = 64 * 1024;
  auto server = testing::start_server(dir_, options);
  const std::string url = "ws://127.0.0.1:" + std::to_string(server->port());
  TestObservation o;
  const std::string good = request_message(o.obs, 77);
  const auto expected = in_process(o.obs, 77)[0];

  std::mt19937 rng(20261218);
  auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  Client client = Client::connect(url);
  constexpr int kMessages = 1500;
  int64_t rss_warm = 0, errors = 0, chunks = 0;
  for (int i = 0; i < kMessages; ++i) {
    if (i == 300) rss_warm = resident_bytes();
    std::string message;
    switch (i % 6) {
      case 0: {  // a few bytes of a good message changed
        message = good;
        const size_t flips = 1 + pick(8);
        for (size_t f = 0; f < flips; ++f) message[pick(message.size())] ^= static_cast<char>(1 + pick(255));
        break;
      }
      case 1:  // a good message cut short
        message = good.substr(0, pick(good.size()));
        break;
      case 2: {  // random bytes
        message.resize(pick(3000));
        for (auto& c : message) c = static_cast<char>(rng());
        break;
      }
      case 3: {  // random msgpack
        msgpack::Writer w;
        random_value(rng, w, 0);
        message = w.take();
        break;
      }
      case 4: {  // a good message's header bytes changed (types and lengths of the first keys)
        message = good;
        message[pick(64)] = static_cast<char>(rng());
        break;
      }
      default:  // now and then over the size limit, else a good message with bytes spliced in
        if (pick(10) == 0) {
          message.assign(static_cast<size_t>(options.max_message_bytes) + 1 + pick(10000), '\x91');
        } else {
          message = good;
          const size_t at = pick(message.size());
          message.insert(at, message.substr(pick(message.size()), 1 + pick(32)));
        }
    }
    bool text = false;
    const std::string reply = client.request(message, &text);
    if (text) {
      ++errors;
      ASSERT_EQ(reply.rfind("egowam serve: error: ", 0), 0u) << reply;
    } else {
      const auto chunk = parse_action_reply(reply);
      ASSERT_EQ(chunk.steps, expected.steps);
      ASSERT_EQ(chunk.dims, expected.dims);
      for (float v : chunk.values) ASSERT_TRUE(std::isfinite(v));
      ++chunks;
    }
    // A good request keeps its exact answer; now and then on a fresh connection.
    if (i % 100 == 99) {
      testing::expect_same_chunk(client.act(o.obs, 77), expected);
      if (i % 300 == 299) {
        client = Client::connect(url);
      }
    }
  }
  EXPECT_GE(errors + chunks, kMessages);
  EXPECT_GT(errors, kMessages / 2);
  EXPECT_GT(chunks, 10);  // mutations that stay valid (an image byte changed) are answered with chunks
  const int64_t growth = resident_bytes() - rss_warm;
  EXPECT_LT(growth, int64_t(32) << 20) << "resident memory grew by " << growth << " bytes over " << kMessages - 300
                                       << " messages";
  const auto stats = server->stats();
  EXPECT_EQ(stats.requests, stats.errors + stats.replies);
  EXPECT_EQ(stats.errors, errors);
}

}  // namespace
}  // namespace egowam::serve
