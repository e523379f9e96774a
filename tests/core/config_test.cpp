#include "egowam/core/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "egowam/core/config_schema.h"
#include "egowam/core/fs.h"

namespace egowam {
namespace {

TEST(Config, DottedOverridesParseYamlScalarsAndCreateMaps) {
  Config config = Config::from_string("train: {lr: 0.001, steps: 10}\n");
  config.apply_overrides({"train.lr=3e-4", "model.world.head=flow3d", "train.betas=[0.8, 0.9]"});
  EXPECT_DOUBLE_EQ(config.get<double>("train.lr"), 3e-4);
  EXPECT_EQ(config.get<int>("train.steps"), 10);
  EXPECT_EQ(config.get<std::string>("model.world.head"), "flow3d");
  EXPECT_EQ(config.get<std::vector<double>>("train.betas"), (std::vector<double>{0.8, 0.9}));
}

// A misspelt override would be set and read by nothing: it is an error naming the key and
// the closest known one, unless --allow-unknown (then a warning, and it applies).
TEST(Config, UnknownOverrideIsAnErrorNamingTheClosestKey) {
  Config config = Config::from_string("train: {lr: 0.001}\nmodel: {vision: {max_pool: true}}\n", "preset.yaml");
  testing::internal::CaptureStderr();
  config.apply_overrides({"train.lr=3e-4", "model.vision.max_pool=false", "train.data.robot=[a, b]",
                          "train.batch.relabel=16", "model.embodiments.relabel.proprio_dim=14"});
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");  // named maps are known: no "misspelt?"
  try {
    config.apply_override("model.vision.max_pol=false");
    FAIL() << "expected an error";
  } catch (const UsageError& e) {
    std::string message = e.what();
    EXPECT_NE(message.find("model.vision.max_pol=false"), std::string::npos) << message;
    EXPECT_NE(message.find("did you mean 'model.vision.max_pool'"), std::string::npos) << message;
  }
  EXPECT_FALSE(config.has("model.vision.max_pol"));
  set_allow_unknown_keys(true);
  testing::internal::CaptureStderr();
  config.apply_override("model.vision.max_pol=false");
  const std::string err = testing::internal::GetCapturedStderr();
  set_allow_unknown_keys(false);
  EXPECT_NE(err.find("model.vision.max_pol=false"), std::string::npos) << err;
  EXPECT_FALSE(config.get<bool>("model.vision.max_pol"));
}

// Misspelt keys inside a YAML file (issue 15, finding 7): an error naming the file, the key
// and the closest known key.
TEST(Config, UnknownKeyInAFileIsAnErrorNamingFileAndKey) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_config_unknown";
  std::filesystem::create_directories(dir);
  struct Case {
    std::string yaml, key, nearest;
  };
  for (const Case& c : {Case{"train: {lrr: 0.1}\n", "train.lrr", "train.lr"},
                        Case{"train: {stpes: 10}\n", "train.stpes", "train.steps"},
                        Case{"modle: {image_size: [64, 64]}\n", "modle", "model"}}) {
    std::string path = (dir / "exp.yaml").string();
    fs::write_text_atomic(path, "defaults: [smoke]\n" + c.yaml);
    try {
      Config::load(path);
      FAIL() << "expected an error for " << c.key;
    } catch (const Error& e) {
      std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << message;
      EXPECT_NE(message.find("'" + c.key + "'"), std::string::npos) << message;
      EXPECT_NE(message.find("did you mean '" + c.nearest + "'"), std::string::npos) << message;
    }
    set_allow_unknown_keys(true);
    testing::internal::CaptureStderr();
    EXPECT_NO_THROW(Config::load(path));
    EXPECT_NE(testing::internal::GetCapturedStderr().find(c.key), std::string::npos);
    set_allow_unknown_keys(false);
  }
  std::filesystem::remove_all(dir);
}

// Keys that are not plain names (fuzzing found a list as a key escaping as a yaml-cpp
// exception, and a long escaped key that a saved config could not read back): errors
// naming the file.
TEST(Config, KeysThatAreNotPlainNamesAreErrorsNamingTheFile) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_config_keys";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "bad.yaml").string();
  for (const std::string& yaml : {std::string("train: {[a]: 1}\n"), std::string("? [a]\n: 1\n"),
                                  std::string("train: {\"a\\x01b\": 1}\n")}) {
    fs::write_text_atomic(path, yaml);
    try {
      Config::load(path);
      FAIL() << "expected an error for " << yaml;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  Config config = Config::load("smoke");
  EXPECT_THROW(config.apply_override(std::string("train.data.a\x01b=/x")), Error);
  EXPECT_THROW(Config::from_string("abc", "scalar.yaml"), Error);
  std::filesystem::remove_all(dir);
}

// A key name must survive dump() and a parse (RUN/config.yaml is read again by --resume):
// invalid UTF-8 and over-long names are refused on the way in, valid UTF-8 round-trips.
TEST(Config, KeyNamesAreValidUtf8OfBoundedLengthAndRoundTrip) {
  EXPECT_EQ(key_name_problem("train"), "");
  EXPECT_EQ(key_name_problem("caf\xc3\xa9_\xe6\x89\x8b_\xf0\x9f\xa4\x96"), "");  // é, 手, 🤖
  EXPECT_EQ(key_name_problem(std::string(kMaxKeyNameBytes, 'a')), "");
  for (const std::string& bad : {std::string(kMaxKeyNameBytes + 1, 'a'), std::string("a\xe8 b"),  // truncated
                                 std::string("\xc0\x80"),                                     // overlong NUL
                                 std::string("\xed\xa0\x80"),                                // surrogate
                                 std::string("\xf4\x90\x80\x80"),                           // past U+10FFFF
                                 std::string("\x80"), std::string("a\tb"), std::string()})
    EXPECT_NE(key_name_problem(bad), "") << bad;

  // The fuzz finding (tests/io/fuzz/regressions/config/dump-long-non-ascii-key): a long key
  // with a stray byte parsed, and its escaped dump did not parse again.
  const std::string long_bad = "m" + std::string(600, 'x') + "\xe8 y" + std::string(600, 'z');
  try {
    Config::from_string(long_bad + ": 1\n", "long.yaml");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("long.yaml"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Config::from_string("a: [{\"\xff\": 1}]\n", "list.yaml"), Error);  // keys inside lists too
  Config config = Config::load("smoke");
  EXPECT_THROW(config.apply_override("train.data." + std::string(kMaxKeyNameBytes + 1, 'd') + "=/x"), Error);
  EXPECT_THROW(config.apply_override("train.data={\"a\\x14b\": /x}"), UsageError);  // keys inside the value

  const std::string name = "caf\xc3\xa9";
  Config utf8 = Config::from_string("train: {data: {" + name + ": /x}}\n", "utf8.yaml");
  Config again = Config::from_string(utf8.dump(), "dumped.yaml");
  EXPECT_EQ(again.get<std::string>("train.data." + name), "/x");
}

// Every literal dotted key the code reads is in the schema, so strictness never refuses a
// key some struct reads. (Keys read relative to a sub() are checked through the presets.) The
// option tables' keys are known in this core-only binary too, which links no table
// (cmake/option_keys.cmake lists them from src/).
TEST(Config, EveryKeyTheCodeReadsIsKnown) {
  const std::regex read_call(R"re((?:get<[^>]*>\(|has\(|read\(config, |\.(?:add|require)\(\s*)"([a-z_0-9]+(?:\.[a-z_0-9*]+)+)")re");
  int keys = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(fs::join(EGOWAM_SOURCE_DIR, "src"))) {
    auto ext = entry.path().extension();
    if (ext != ".cpp" && ext != ".h") continue;
    std::string text = fs::read_text(entry.path().string());
    for (std::sregex_iterator it(text.begin(), text.end(), read_call), end; it != end; ++it) {
      std::string key = (*it)[1];
      ++keys;
      EXPECT_TRUE(is_known_key(key)) << entry.path() << " reads '" << key << "', which no option table, preset or "
                                     << "kOptionalKeys (src/core/config_schema.cpp) declares";
    }
  }
  EXPECT_GT(keys, 80);  // the scan found the readers and the tables' rows
  EXPECT_TRUE(is_known_key("train.dist.check_every"));  // a trainer table row no preset sets
  EXPECT_TRUE(is_known_key("model.embodiments.dog.action_loss_weight"));
  EXPECT_FALSE(is_known_key("train.lrr"));
  EXPECT_FALSE(is_known_key("modle.trunk"));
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
  fs::write_text_atomic((dir / "base.yaml").string(), "model: {trunk: {width: 64, depth: 2}}\ntrain: {lr: 0.1}\n");
  fs::write_text_atomic((dir / "child.yaml").string(),
                        "defaults: [" + (dir / "base.yaml").string() + "]\nmodel: {trunk: {depth: 4}}\n");
  Config config = Config::load((dir / "child.yaml").string());
  EXPECT_EQ(config.get<int>("model.trunk.width"), 64);
  EXPECT_EQ(config.get<int>("model.trunk.depth"), 4);
  EXPECT_DOUBLE_EQ(config.get<double>("train.lr"), 0.1);
  EXPECT_FALSE(config.has("defaults"));
  // The dump reloads to the same values.
  Config again = Config::from_string(config.dump());
  EXPECT_EQ(again.get<int>("model.trunk.depth"), 4);
  std::filesystem::remove_all(dir);
}

// Two bases sharing a base (a diamond) is not a cycle (issue 15, finding 11); a file
// reaching itself is, and the message shows the chain.
TEST(Config, DefaultsDiamondLoadsAndACycleIsNamed) {
  auto dir = std::filesystem::temp_directory_path() / "egowam_config_diamond";
  std::filesystem::create_directories(dir);
  auto file = [&](const std::string& name) { return (dir / (name + ".yaml")).string(); };
  fs::write_text_atomic(file("d"), "train: {lr: 0.1}\n");
  fs::write_text_atomic(file("b"), "defaults: [" + file("d") + "]\ntrain: {steps: 2}\n");
  fs::write_text_atomic(file("c"), "defaults: [" + file("d") + "]\ntrain: {lr: 0.3}\n");
  fs::write_text_atomic(file("a"), "defaults: [" + file("b") + ", " + file("c") + "]\n");
  Config config = Config::load(file("a"));
  EXPECT_EQ(config.get<int>("train.steps"), 2);
  EXPECT_DOUBLE_EQ(config.get<double>("train.lr"), 0.3);
  fs::write_text_atomic(file("d"), "defaults: [" + file("a") + "]\n");
  try {
    Config::load(file("a"));
    FAIL() << "expected a cycle";
  } catch (const Error& e) {
    std::string message = e.what();
    EXPECT_NE(message.find("cycle"), std::string::npos) << message;
    EXPECT_NE(message.find(file("b") + " -> "), std::string::npos) << message;
  }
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
