#include "egowam/core/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "egowam/core/fs.h"

namespace egowam {
namespace {

TEST(Config, DottedOverridesParseYamlScalarsAndCreateMaps) {
  Config config = Config::from_string("train: {lr: 0.001, steps: 10}\n");
  config.apply_overrides({"train.lr=3e-4", "model.world.head=flow3d", "data.sizes=[32, 16]"});
  EXPECT_DOUBLE_EQ(config.get<double>("train.lr"), 3e-4);
  EXPECT_EQ(config.get<int>("train.steps"), 10);
  EXPECT_EQ(config.get<std::string>("model.world.head"), "flow3d");
  EXPECT_EQ(config.get<std::vector<int>>("data.sizes"), (std::vector<int>{32, 16}));
}

// An override of a key the config lacks still applies, with a warning naming it: a misspelt
// key is otherwise read by nothing, silently.
TEST(Config, OverridingAnAbsentKeyWarnsAndNamesIt) {
  Config config = Config::from_string("train: {lr: 0.001}\nmodel: {vision: {max_pool: true}}\n", "preset.yaml");
  testing::internal::CaptureStderr();
  config.apply_overrides({"train.lr=3e-4", "model.vision.max_pool=false"});
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  testing::internal::CaptureStderr();
  config.apply_override("model.vision.max_pol=false");
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("preset.yaml"), std::string::npos) << err;
  EXPECT_NE(err.find("model.vision.max_pol=false"), std::string::npos) << err;
  EXPECT_FALSE(config.get<bool>("model.vision.max_pol"));
}

TEST(Config, CopiesAreIndependent) {
  Config original = Config::from_string("model: {embodiments: {robot: 1, human: 2}}\n");
  Config copy = original;
  copy.set_node("model.embodiments", YAML::Node(YAML::NodeType::Map));
  copy.set("model.width", 8);
  EXPECT_EQ(original.get<int>("model.embodiments.human"), 2);
  EXPECT_FALSE(original.has("model.width"));
  Config assigned;
  assigned = original;
  assigned.set("model.embodiments.robot", 5);
  EXPECT_EQ(original.get<int>("model.embodiments.robot"), 1);
}

TEST(Config, MissingAndMistypedKeysNameSourceAndKey) {
  Config config = Config::from_string("train: {lr: fast}\n", "exp.yaml");
  try {
    config.get<double>("train.lr");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    std::string message = e.what();
    EXPECT_NE(message.find("exp.yaml"), std::string::npos) << message;
    EXPECT_NE(message.find("train.lr"), std::string::npos) << message;
    EXPECT_NE(message.find("fast"), std::string::npos) << message;
  }
  EXPECT_THROW(config.get<int>("train.missing"), Error);
  EXPECT_EQ(config.get<int>("train.missing", 7), 7);
  EXPECT_THROW(config.apply_override("no-equals-sign"), UsageError);
}

TEST(Config, DefaultsAreMergedDeeplyBeforeTheFile) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_config_test";
  std::filesystem::create_directories(dir);
  fs::write_text_atomic((dir / "base.yaml").string(), "model: {width: 64, depth: 2}\ntrain: {lr: 0.1}\n");
  fs::write_text_atomic((dir / "child.yaml").string(),
                        "defaults: [" + (dir / "base.yaml").string() + "]\nmodel: {depth: 4}\n");
  Config config = Config::load((dir / "child.yaml").string());
  EXPECT_EQ(config.get<int>("model.width"), 64);
  EXPECT_EQ(config.get<int>("model.depth"), 4);
  EXPECT_DOUBLE_EQ(config.get<double>("train.lr"), 0.1);
  EXPECT_FALSE(config.has("defaults"));
  // The dump reloads to the same values.
  Config again = Config::from_string(config.dump());
  EXPECT_EQ(again.get<int>("model.depth"), 4);
  std::filesystem::remove_all(dir);
}

TEST(Config, EveryShippedPresetLoads) {
  for (const char* preset : {"smoke", "sim-small", "paper"}) {
    if (!fs::exists(fs::join(config_dir(), std::string(preset) + ".yaml"))) continue;
    EXPECT_NO_THROW(Config::load(preset)) << preset;
  }
  EXPECT_THROW(Config::load("no-such-preset"), Error);
}

}  // namespace
}  // namespace egowam
