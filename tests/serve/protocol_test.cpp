#include "egowam/serve/protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace egowam::serve {
namespace {

ModelSpec spec() {
  ModelSpec s;
  s.checkpoint = "run/checkpoints/step_10";
  s.checkpoint_fingerprint = "abc";
  s.normalizer_hash = "def";
  s.weights = "raw";
  s.rotation = "ypr";
  s.image_height = 8;
  s.image_width = 6;
  s.chunk_k = 4;
  s.action_dim = 14;
  s.max_message_bytes = 1000;
  s.embodiments = {{"human", 14, 0, 1.0}, {"robot", 14, 2, 1.5}};
  return s;
}

struct Images {
  std::vector<uint8_t> ego = std::vector<uint8_t>(8 * 6 * 3), wrist = std::vector<uint8_t>(8 * 6 * 3, 9);
  policy::Observation obs;
  Images() {
    for (size_t i = 0; i < ego.size(); ++i) ego[i] = static_cast<uint8_t>(i);
    obs.embodiment = "robot";
    obs.ego = {ego.data(), 8, 6};
    obs.wrist = {{wrist.data(), 8, 6}, {wrist.data(), 8, 6}};
    for (int i = 0; i < 14; ++i) obs.proprio.push_back(0.5f * static_cast<float>(i));
  }
};

TEST(Protocol, RequestRoundTrips) {
  Images images;
  Request r;
  parse_request(request_message(images.obs, 7), spec(), {}, r);
  EXPECT_EQ(r.observation.embodiment, "robot");
  ASSERT_TRUE(r.noise_seed.has_value());
  EXPECT_EQ(*r.noise_seed, 7u);
  EXPECT_EQ(r.observation.proprio, images.obs.proprio);
  EXPECT_EQ(r.observation.ego.height, 8);
  EXPECT_EQ(r.observation.ego.width, 6);
  EXPECT_EQ(std::memcmp(r.observation.ego.data, images.ego.data(), images.ego.size()), 0);
  ASSERT_EQ(r.observation.wrist.size(), 2u);
  EXPECT_EQ(r.observation.wrist[1].data[0], 9);
  // A human (no wrist cameras) observation: wrist images are not needed.
  images.obs.embodiment = "human";
  images.obs.wrist.clear();
  parse_request(request_message(images.obs), spec(), {}, r);
  EXPECT_FALSE(r.noise_seed.has_value());
  EXPECT_TRUE(r.observation.wrist.empty());
  // Seeds above INT64_MAX (derive_seed's) travel as msgpack uint64.
  parse_request(request_message(images.obs, ~uint64_t(0) - 5), spec(), {}, r);
  EXPECT_EQ(*r.noise_seed, ~uint64_t(0) - 5);
}

TEST(Protocol, ResizeAcceptsOtherImageSizes) {
  Images images;
  std::vector<uint8_t> big(20 * 30 * 3);
  images.obs.ego = {big.data(), 20, 30};
  Request r;
  EXPECT_THROW(parse_request(request_message(images.obs), spec(), {}, r), RequestError);
  parse_request(request_message(images.obs, std::nullopt, true), spec(), {}, r);
  EXPECT_EQ(r.observation.ego.height, 20);
  EXPECT_EQ(r.observation.ego.width, 30);
}

TEST(Protocol, BadRequestsNameKeyAndExpectation) {
  Images images;
  Request r;
  auto message_of = [&](auto change) {
    Images copy;
    change(copy.obs);
    return request_message(copy.obs);
  };
  auto expect = [&](const std::string& message, std::vector<std::string> parts) {
    try {
      parse_request(message, spec(), {}, r);
      ADD_FAILURE() << "expected an error with " << parts[0];
    } catch (const RequestError& e) {
      for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  expect(message_of([](policy::Observation& o) { o.proprio.resize(3); }),
         {"observation/proprio", "float32 [14]", "got float32 [3]"});
  expect(message_of([](policy::Observation& o) { o.proprio[5] = INFINITY; }), {"observation/proprio[5]", "inf"});
  expect(message_of([](policy::Observation& o) { o.embodiment = "cat\x01"; }), {"'cat\\x01'", "human, robot"});
  expect(message_of([](policy::Observation& o) { o.wrist.clear(); }), {"observation/wrist_left: missing", "[8, 6, 3]"});
  expect(message_of([](policy::Observation& o) { o.ego.height = 4; }), {"observation/ego", "got uint8 [4, 6, 3]"});
  // A message cut short.
  std::string m = request_message(images.obs);
  m.resize(m.size() - 3);
  expect(m, {"not msgpack", "truncated"});
}

TEST(Protocol, ReplyRoundTripsWithTiming) {
  policy::ActionChunk chunk;
  chunk.steps = 3;
  chunk.dims = 2;
  chunk.values = {1, 2, 3, 4, 5, 6.5f};
  ServerTiming timing{12.5, 13.0, 20.0};
  ServerTiming back;
  const auto parsed = parse_action_reply(action_reply(chunk, timing), &back);
  EXPECT_EQ(parsed.steps, 3);
  EXPECT_EQ(parsed.dims, 2);
  EXPECT_EQ(parsed.values, chunk.values);
  EXPECT_EQ(back.infer_ms, 12.5);
  EXPECT_EQ(back.total_ms, 13.0);
  EXPECT_EQ(back.prev_total_ms, 20.0);
  // numpy's marker keys are bin, the rest str (openpi's packer).
  const std::string reply = action_reply(chunk, {});  // the decoded value points into it
  const auto v = msgpack::decode(reply);
  EXPECT_EQ(v.map[0].first.type, msgpack::Value::Type::kStr);
  EXPECT_EQ(v.find("actions")->map[0].first.type, msgpack::Value::Type::kBin);
  EXPECT_EQ(v.find("actions")->find("dtype")->bytes, "<f4");
}

TEST(Protocol, MetadataRoundTrips) {
  const ModelSpec s = spec();
  const ModelSpec back = parse_metadata(metadata_message(s));
  EXPECT_EQ(back.checkpoint, s.checkpoint);
  EXPECT_EQ(back.rotation, "ypr");
  EXPECT_EQ(back.image_height, 8);
  EXPECT_EQ(back.image_width, 6);
  EXPECT_EQ(back.max_message_bytes, 1000);
  EXPECT_EQ(back.embodiment("robot").wrist_cameras, 2);
  EXPECT_EQ(back.embodiment("robot").horizon_s, 1.5);
  EXPECT_EQ(back.default_embodiment(), "robot");
  EXPECT_EQ(step_layout("rot6d").size(), 20u);
  EXPECT_EQ(step_layout("ypr")[13], "right_gripper");
}

}  // namespace
}  // namespace egowam::serve
