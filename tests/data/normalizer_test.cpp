#include "egowam/data/normalizer.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "egowam/core/error.h"
#include "egowam/core/fs.h"

namespace egowam::data {
namespace {

QuantileRange range3() {
  QuantileRange range;
  range.q01 = {-2.0, 0.5, 7.0};
  range.q99 = {2.0, 1.5, 7.0};  // third dimension has zero range
  range.count = 42;
  return range;
}

TEST(Normalizer, QuantilesMapToPlusMinusOne) {
  const QuantileRange range = range3();
  std::vector<float> rows = {-2.0f, 0.5f, 7.0f,  // q01
                             2.0f, 1.5f, 7.0f,   // q99
                             0.0f, 1.0f, 9.0f,   // midpoints; off-value in the zero-range dim
                             6.0f, 3.5f, 7.0f};  // outside: not clipped
  range.normalize(rows.data(), 4);
  const std::vector<float> expected = {-1, -1, 0, 1, 1, 0, 0, 0, 0, 3, 5, 0};
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_NEAR(rows[i], expected[i], 1e-6) << i;
}

TEST(Normalizer, DenormalizeIsTheInverse) {
  const QuantileRange range = range3();
  std::vector<float> rows = {-1.7f, 0.61f, 7.0f, 3.3f, 1.49f, 7.0f};
  const std::vector<float> original = rows;
  range.normalize(rows.data(), 2);
  for (float v : rows) EXPECT_TRUE(std::isfinite(v));
  range.denormalize(rows.data(), 2);
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_NEAR(rows[i], original[i], 1e-6) << i;
  // The zero-range dimension inverts to its q01 from any normalised value.
  std::vector<float> zero = {0.0f, 0.0f, 0.3f};
  range.denormalize(zero.data(), 1);
  EXPECT_FLOAT_EQ(zero[2], 7.0f);
}

// The idle human gripper of the 2026-12-13 study: q01 8.788e-5, q99 8.999e-5 (range 2.1e-6,
// just above the old 1e-6 cut-off) turned a settling finger (value 0) into a target of -84.
TEST(Normalizer, RangeBelowItsFloorIsDegenerateAndValuesAreClipped) {
  QuantileRange range;
  range.q01 = {0.0, 8.788e-5, -0.1};
  range.q99 = {0.2, 8.999e-5, -0.1 + 0.0027};  // position 20 cm; idle gripper; IK-jitter rot6d component
  range.mark_degenerate({1e-3, 1e-3, 0.0087});
  range.clip = 2.0;
  EXPECT_EQ(range.degenerate_dims(), (std::vector<int64_t>{1, 2}));
  std::vector<float> rows = {0.1f, 0.0f, -0.0987f,  // mid; the settling finger; jitter
                             0.9f, 1.0f, 0.5f};     // far outside: clipped
  range.normalize(rows.data(), 2);
  const std::vector<float> expected = {0, 0, 0, 2, 0, 0};
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_NEAR(rows[i], expected[i], 1e-6) << i;
  for (float v : rows) EXPECT_LE(std::abs(v), 2.0f);
  // Degenerate dims invert to the midpoint, others exactly inside the bound.
  std::vector<float> back = {0.5f, 0.3f, -0.7f};
  range.denormalize(back.data(), 1);
  EXPECT_NEAR(back[0], 0.15, 1e-6);
  EXPECT_NEAR(back[1], 0.5 * (8.788e-5 + 8.999e-5), 1e-9);
  EXPECT_NEAR(back[2], -0.1 + 0.00135, 1e-7);
  // Without floors (an old file) the same range would have amplified the settling finger.
  QuantileRange old = range;
  old.degenerate.clear();
  old.clip = 0;
  std::vector<float> finger = {0.1f, 0.0f, -0.1f};
  old.normalize(finger.data(), 1);
  EXPECT_LT(finger[1], -80.0f);
}

TEST(Normalizer, VersionTwoKeepsDegenerateAndClipVersionOneStillLoads) {
  NormalizerStats stats;
  QuantileRange r = range3();
  r.mark_degenerate({0.1, 2.0, 0.1});  // the 1.0-wide second dim is below a 2.0 floor
  r.clip = 1.5;
  stats.ranges["robot"]["action"] = r;
  const auto json = stats.to_json();
  EXPECT_EQ(json["version"].get<int>(), 2);
  EXPECT_EQ(json["embodiments"]["robot"]["action"]["degenerate"], nlohmann::json({0, 1, 1}));
  const auto back = NormalizerStats::from_json(json, "mem").at("robot", "action");
  EXPECT_EQ(back.degenerate_dims(), (std::vector<int64_t>{1, 2}));
  EXPECT_DOUBLE_EQ(back.clip, 1.5);
  // Version 1 (checkpoints trained before): no degenerate list, no clipping.
  auto v1 = json;
  v1["version"] = 1;
  v1["embodiments"]["robot"]["action"].erase("degenerate");
  v1["embodiments"]["robot"]["action"].erase("clip");
  const auto old = NormalizerStats::from_json(v1, "mem").at("robot", "action");
  EXPECT_EQ(old.degenerate_dims(), (std::vector<int64_t>{2}));
  EXPECT_EQ(old.clip, 0.0);
  auto bad = json;
  bad["embodiments"]["robot"]["action"]["degenerate"] = {0, 1};
  try {
    NormalizerStats::from_json(bad, "run/stats.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("run/stats.json: embodiments.robot.action.degenerate"), std::string::npos)
        << e.what();
  }
  bad = json;
  bad["embodiments"]["robot"]["action"]["clip"] = -1;
  EXPECT_THROW(NormalizerStats::from_json(bad, "x"), Error);
}

TEST(Normalizer, JsonRoundTripAndFile) {
  NormalizerStats stats;
  stats.ranges["robot"]["action"] = range3();
  QuantileRange p;
  p.q01 = {0.1234567890123456789};
  p.q99 = {0.9876543210987654321};
  stats.ranges["human"]["proprio"] = p;
  stats.attributes["chunk_k"] = "8";  // (a rotation attribute would need 14 or 20 dimensions)
  const NormalizerStats back = NormalizerStats::from_json(stats.to_json(), "mem");
  EXPECT_EQ(back.at("robot", "action").q01, stats.at("robot", "action").q01);
  EXPECT_EQ(back.at("robot", "action").q99, stats.at("robot", "action").q99);
  EXPECT_EQ(back.at("robot", "action").count, 42);
  EXPECT_EQ(back.at("human", "proprio").q99[0], p.q99[0]);  // bit-exact
  EXPECT_EQ(back.attributes.at("chunk_k"), "8");

  const std::string path = ::testing::TempDir() + "/egowam_stats_test.json";
  stats.save(path);
  const NormalizerStats loaded = NormalizerStats::load(path);
  EXPECT_EQ(loaded.at("human", "proprio").q01, p.q01);
  std::remove(path.c_str());
}

TEST(Normalizer, ErrorsNameTheSource) {
  NormalizerStats stats;
  stats.ranges["robot"]["action"] = range3();
  EXPECT_THROW(stats.at("human", "action"), Error);
  EXPECT_THROW(stats.at("robot", "proprio"), Error);
  nlohmann::json bad = stats.to_json();
  bad["embodiments"]["robot"]["action"]["q99"] = {1.0};
  try {
    NormalizerStats::from_json(bad, "ds/stats.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ds/stats.json: embodiments.robot.action"), std::string::npos) << e.what();
  }
  nlohmann::json inverted = stats.to_json();
  inverted["embodiments"]["robot"]["action"]["q99"] = {-3.0, 1.5, 7.0};
  EXPECT_THROW(NormalizerStats::from_json(inverted, "x"), Error);
  EXPECT_THROW(NormalizerStats::from_json(nlohmann::json::object(), "x"), Error);
  const std::string path = ::testing::TempDir() + "/egowam_stats_bad.json";
  fs::write_text_atomic(path, "{not json");
  EXPECT_THROW(NormalizerStats::load(path), Error);
  EXPECT_THROW(NormalizerStats::load(path + ".missing"), Error);
  std::remove(path.c_str());
}

// stats.json whose rotation attribute was changed is refused (its ranges have the other
// layout's dimensions), stats of another rotation than the config's are refused naming both,
// and a missing embodiment names the file.
TEST(Normalizer, RotationAttributeAndMissingEmbodimentNameTheFile) {
  NormalizerStats stats;
  QuantileRange ypr;
  ypr.q01.assign(14, -1.0);
  ypr.q99.assign(14, 1.0);
  stats.ranges["robot"]["action"] = ypr;
  stats.ranges["robot"]["proprio"] = ypr;
  stats.attributes["rotation"] = "ypr";
  const std::string path = ::testing::TempDir() + "/egowam_stats_rotation.json";
  stats.save(path);
  const NormalizerStats loaded = NormalizerStats::load(path);
  EXPECT_NO_THROW(loaded.check_rotation("ypr", "cfg.yaml: data.rotation"));
  try {
    loaded.check_rotation("rot6d", "cfg.yaml: data.rotation");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": attributes.rotation = 'ypr', but cfg.yaml: data.rotation = 'rot6d'"),
              std::string::npos) << e.what();
  }
  try {
    loaded.at("human", "action");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": normaliser stats have no embodiment 'human' (have: robot)"),
              std::string::npos) << e.what();
  }
  // The attribute edited in the file.
  nlohmann::json edited = nlohmann::json::parse(fs::read_text(path));
  edited["attributes"]["rotation"] = "rot6d";
  fs::write_text_atomic(path, edited.dump());
  try {
    NormalizerStats::load(path);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": attributes.rotation = 'rot6d' (20 values per step), but "
                                                "embodiments.robot.action has 14 dimensions"),
              std::string::npos) << e.what();
  }
  edited["attributes"]["rotation"] = "euler";
  fs::write_text_atomic(path, edited.dump());
  EXPECT_THROW(NormalizerStats::load(path), Error);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace egowam::data
