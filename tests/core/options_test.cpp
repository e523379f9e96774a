#include "egowam/core/options.h"

#include <gtest/gtest.h>

#include "egowam/core/config_schema.h"
#include "error_message.h"

namespace egowam::options {
namespace {

struct Knobs {
  int64_t steps = 10;
  double rate = 0.5;
  bool fast = true;
  std::string mode = "a";
  std::vector<int64_t> sizes{2, 4};
};

const Table<Knobs>& knobs_table() {
  static const auto table = Table<Knobs>()
                                .add("test_knobs.steps", &Knobs::steps, "steps to take", positive())
                                .add("test_knobs.rate", &Knobs::rate, "a rate", in_half_open(0, 1))
                                .add("test_knobs.fast", &Knobs::fast, "go fast")
                                .add("test_knobs.mode", &Knobs::mode, "the mode", one_of({"a", "b"}))
                                .add("test_knobs.sizes", &Knobs::sizes, "sizes", positive())
                                .registered();
  return table;
}
EGOWAM_OPTIONS(knobs_table);

struct Named {
  int64_t dim = 0;
  double weight = 1.0;
};

const Table<Named>& named_table() {
  static const auto table = Table<Named>()
                                .require("test_named.*.dim", &Named::dim, "dimension", positive())
                                .add("test_named.*.weight", &Named::weight, "weight", at_least(0))
                                .registered();
  return table;
}
EGOWAM_OPTIONS(named_table);

TEST(Options, AbsentKeysKeepTheStructsDefaults) {
  const Knobs k = knobs_table().read(Config::from_string("test_knobs: {rate: 0.25}\n", "k.yaml"));
  EXPECT_EQ(k.steps, 10);
  EXPECT_DOUBLE_EQ(k.rate, 0.25);
  EXPECT_TRUE(k.fast);
  EXPECT_EQ(k.mode, "a");
  EXPECT_EQ(k.sizes, (std::vector<int64_t>{2, 4}));
  const Knobs all = knobs_table().read(
      Config::from_string("test_knobs: {steps: 3, rate: 0, fast: false, mode: b, sizes: [1]}\n", "k.yaml"));
  EXPECT_EQ(all.steps, 3);
  EXPECT_DOUBLE_EQ(all.rate, 0.0);
  EXPECT_FALSE(all.fast);
  EXPECT_EQ(all.mode, "b");
  EXPECT_EQ(all.sizes, (std::vector<int64_t>{1}));
}

TEST(Options, AValueOutsideItsBoundNamesFileKeyAndValue) {
  auto message = [](const std::string& yaml) {
    return testing::error_of([&] { knobs_table().read(Config::from_string(yaml, "bad.yaml")); });
  };
  EXPECT_EQ(message("test_knobs: {steps: 0}\n"), "bad.yaml: config key 'test_knobs.steps' = 0 must be positive");
  EXPECT_EQ(message("test_knobs: {rate: 1}\n"), "bad.yaml: config key 'test_knobs.rate' = 1 must be in [0, 1)");
  EXPECT_EQ(message("test_knobs: {mode: c}\n"), "bad.yaml: config key 'test_knobs.mode' = c must be a | b");
  EXPECT_EQ(message("test_knobs: {sizes: [3, -1]}\n"),
            "bad.yaml: config key 'test_knobs.sizes' = [3, -1] must be positive");
  EXPECT_NE(message("test_knobs: {steps: many}\n").find("'test_knobs.steps'"), std::string::npos);
  // The bound is checked on a struct built in code too.
  Knobs k;
  k.rate = -0.5;
  EXPECT_EQ(testing::error_of([&] { knobs_table().check_bounds(k, "code"); }),
            "code: config key 'test_knobs.rate' = -0.5 must be in [0, 1)");
}

TEST(Options, NamedEntriesFillTheStarAndRequiredKeysMustBeSet) {
  Config config = Config::from_string("test_named: {left: {dim: 3}, right: {weight: 2}}\n", "n.yaml");
  Named left;
  named_table().read(config, left, "left");
  EXPECT_EQ(left.dim, 3);
  EXPECT_DOUBLE_EQ(left.weight, 1.0);
  Named right;
  EXPECT_NE(testing::error_of([&] { named_table().read(config, right, "right"); }).find("test_named.right.dim"),
            std::string::npos);
}

TEST(Options, RegisteredRowsAreKnownDocumentedAndKnowTheirDefaults) {
  EXPECT_TRUE(is_registered("test_knobs.steps"));
  EXPECT_TRUE(is_registered("test_named.anything.weight"));
  EXPECT_FALSE(is_registered("test_knobs.stepz"));
  EXPECT_TRUE(is_known_key("test_knobs.rate"));  // the config schema sees every table
  EXPECT_TRUE(is_default_value("test_knobs.steps", YAML::Load("10")));
  EXPECT_FALSE(is_default_value("test_knobs.steps", YAML::Load("11")));
  EXPECT_TRUE(is_default_value("test_knobs.rate", YAML::Load("5.0e-1")));
  EXPECT_TRUE(is_default_value("test_knobs.sizes", YAML::Load("[2, 4]")));
  EXPECT_FALSE(is_default_value("test_knobs.mode", YAML::Load("b")));
  EXPECT_TRUE(is_default_value("test_named.x.weight", YAML::Load("1")));
  EXPECT_FALSE(is_default_value("unregistered.key", YAML::Load("1")));

  const std::string doc = format_options("test_knobs");
  EXPECT_NE(doc.find("| `test_knobs.mode` | string | a | a \\| b | the mode |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `test_knobs.sizes` | list of int | [2, 4] | positive | sizes |"), std::string::npos) << doc;
  EXPECT_EQ(doc.find("test_named"), std::string::npos);
  EXPECT_NE(format_options("test_named").find("| `test_named.*.dim` | int | (required) | positive |"),
            std::string::npos);
  EXPECT_THROW(format_options("no_such_prefix"), Error);
}

}  // namespace
}  // namespace egowam::options
