// Provenance records (run/provenance.h): the differences the study names before it redoes a stage.
#include "egowam/run/provenance.h"

#include <gtest/gtest.h>

#include "egowam/core/config.h"
#include "egowam/core/options.h"

namespace egowam::run {
namespace {

Config yaml(const std::string& text) { return Config::from_string(text, "test.yaml"); }

// Leaf keys by value: numbers compare by value whatever their spelling, a key only one side
// has reads "(none)", and ignored prefixes cover their subtrees only.
TEST(Provenance, ConfigDifferencesNameEachChangedLeaf) {
  const Config a = yaml("train: {lr: 3.0e-4, steps: 10, data: {robot: r}}\nmodel: {width: 64}\n");
  const Config b = yaml("train: {lr: 0.0003, steps: 12, data: {robot: r}, extra: 1}\nmodel: {width: 64}\n");
  EXPECT_EQ(config_differences(a, b), (std::vector<std::string>{"train.extra: (none) -> 1", "train.steps: 10 -> 12"}));
  EXPECT_EQ(config_differences(a, b, {"train.steps"}), (std::vector<std::string>{"train.extra: (none) -> 1"}));
  EXPECT_EQ(config_differences(a, b, {"train.step"}).size(), 2u) << "a prefix is a whole key, not its start";
  EXPECT_TRUE(config_differences(a, a).empty());
}

// A key added to a preset at its option table's default does not make older runs stale; at any
// other value, or a key no table holds, it does.
struct Added {
  double gain = 1.0;
};
const options::Table<Added>& added_table() {
  static const auto table =
      options::Table<Added>().add("provenance_test.gain", &Added::gain, "a setting added later").registered();
  return table;
}
EGOWAM_OPTIONS(added_table);

TEST(Provenance, AKeyAddedAtItsDefaultIsNoDifference) {
  const Config old_run = yaml("train: {steps: 10}\n");
  EXPECT_TRUE(config_differences(old_run, yaml("train: {steps: 10}\nprovenance_test: {gain: 1.0}\n")).empty());
  EXPECT_TRUE(config_differences(yaml("train: {steps: 10}\nprovenance_test: {gain: 1}\n"), old_run).empty());
  EXPECT_EQ(config_differences(old_run, yaml("train: {steps: 10}\nprovenance_test: {gain: 2}\n")),
            (std::vector<std::string>{"provenance_test.gain: (none) -> 2"}));
  EXPECT_EQ(config_differences(old_run, yaml("train: {steps: 10}\nprovenance_test: {other: 1.0}\n")),
            (std::vector<std::string>{"provenance_test.other: (none) -> 1"}));
}

TEST(Provenance, JsonDifferencesNameThePathOfEachChange) {
  const nlohmann::json a = {{"options", {{"split", "id"}, {"episodes", 100}}}, {"fingerprint", "x"}};
  nlohmann::json b = a;
  b["options"]["episodes"] = 200;
  b["options"]["blind"] = true;
  EXPECT_EQ(json_differences(a, b),
            (std::vector<std::string>{"options.blind: (none) -> true", "options.episodes: 100 -> 200"}));
  EXPECT_TRUE(json_differences(a, a).empty());
  EXPECT_EQ(join_differences({"a", "b", "c"}, 2), "a; b; ... (1 more)");
  EXPECT_EQ(join_differences({"a", "b"}), "a; b");
}

// train.data: one folder or a list per embodiment, in the config's order.
TEST(Provenance, TrainingDatasetsAreTheConfigsFoldersInOrder) {
  const Config c = yaml("train: {data: {robot: [a, b], human: h}}\n");
  EXPECT_EQ(training_datasets(c), (std::vector<std::pair<std::string, std::string>>{{"robot", "a"}, {"robot", "b"}, {"human", "h"}}));
  EXPECT_TRUE(training_datasets(yaml("model: {}\n")).empty());
}

}  // namespace
}  // namespace egowam::run
