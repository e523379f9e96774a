#include "egowam/model/model_config.h"

#include <gtest/gtest.h>

#include "egowam/core/error.h"
#include "egowam/core/options.h"
#include "egowam/model/bench.h"
#include "egowam/model/vision_stem.h"
#include "egowam/model/wam.h"
#include "error_message.h"
#include "fixture.h"

namespace egowam::model {
namespace {

using testing::ModelTest;

// Runs `f`, expecting an egowam::Error whose message contains every fragment.
template <typename F>
void expect_error(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    FAIL() << "no error thrown";
  } catch (const Error& e) {
    for (const auto& fragment : fragments) EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST_F(ModelTest, PresetsParse) {
  auto smoke = ModelConfig::from_config(Config::load("smoke"));
  EXPECT_EQ(smoke.chunk_k, 10);
  ASSERT_EQ(smoke.embodiments.size(), 2u);
  EXPECT_EQ(smoke.embodiments[0].name, "human");  // sorted: ids do not depend on YAML order
  EXPECT_EQ(smoke.embodiments[1].wrist_cameras, 2);
  auto paper = ModelConfig::from_config(Config::load("paper"));
  EXPECT_EQ(paper.trunk.width, 256);
  EXPECT_EQ(paper.trunk.depth, 16);
  EXPECT_EQ(paper.trunk.heads, 8);
  EXPECT_EQ(paper.action_tokens, 64);
  EXPECT_EQ(paper.chunk_k, 100);
  auto sim = ModelConfig::from_config(Config::load("sim-small"));
  EXPECT_EQ(sim.image_height, 64);
}

TEST_F(ModelTest, ActionDimFollowsRotation) {
  auto config = testing::smoke_config();
  config.apply_override("data.rotation=rot6d");
  EXPECT_EQ(ModelConfig::from_config(config).action_dim, 20);
}

TEST_F(ModelTest, UnknownHeadFails) {
  auto config = testing::smoke_config();
  config.apply_override("model.world.head=video");
  expect_error([&] { ModelConfig::from_config(config); }, {"model.world.head", "'video'", "flow3d"});
}

TEST_F(ModelTest, WidthNotDivisibleByHeadsFails) {
  auto config = testing::smoke_config();
  config.apply_override("model.trunk.heads=3");
  expect_error([&] { ModelConfig::from_config(config); }, {"model.trunk.width", "32", "model.trunk.heads", "3"});
  auto head = testing::smoke_config("dino");
  head.apply_override("model.world.dino.wide_heads=5");
  expect_error([&] { ModelConfig::from_config(head); }, {"model.world.dino.wide_width", "64", "5"});
}

// Each model setting is written once: every `model.*` leaf the shipped presets set is a row of
// the model's option tables (model_config.cpp), except the heads' own options (their entries
// read those) and the loss weighting, an enum; and the tables' bounds hold for config and code.
TEST_F(ModelTest, EveryModelSettingOfThePresetsIsAnOptionRow) {
  int rows = 0;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& node,
                                                                         const std::string& key) {
    if (node.IsMap()) {
      for (const auto& item : node) walk(item.second, key + "." + item.first.as<std::string>());
      return;
    }
    for (const auto& head : world_head_names())
      if (key.rfind("model.world." + head + ".", 0) == 0) return;
    if (key == "model.loss_weighting" || key == "model.image_size") return;
    ++rows;
    EXPECT_TRUE(options::is_registered(key)) << key << " is set by a preset but no option table reads it";
  };
  for (const std::string preset : {"smoke", "sim-small", "paper"}) walk(Config::load(preset).root()["model"], "model");
  EXPECT_GT(rows, 30);
  auto config = testing::smoke_config();
  config.apply_override("model.trunk.drop_path=1");
  expect_error([&] { ModelConfig::from_config(config); }, {"'model.trunk.drop_path' = 1", "[0, 1)"});
  ModelConfig m = testing::smoke_model();
  m.embodiments[0].wrist_cameras = 1;
  expect_error([&] { m.validate(); }, {"model.embodiments.human.wrist_cameras' = 1", "0 | 2"});
}

TEST_F(ModelTest, MissingStemForEmbodimentFails) {
  auto m = testing::smoke_model();
  Wam wam(m);
  auto batch = testing::random_batch(m, "human", 2);
  batch.embodiment = "dog";
  expect_error([&] { wam->loss({batch}); }, {"'dog'", "model.embodiments", "human, robot"});
  // Wrist images for an embodiment without a wrist stem.
  auto human = testing::random_batch(m, "human", 2);
  human.wrist = torch::rand({2, 2, 3, 32, 32});
  expect_error([&] { wam->loss({human}); }, {"human", "wrist", "wrist_cameras"});
  // A robot batch without its wrist images.
  auto robot = testing::random_batch(m, "robot", 2);
  robot.wrist = torch::Tensor();
  expect_error([&] { wam->loss({robot}); }, {"robot", "wrist_cameras", "2"});
  // An embodiment entry without proprio_dim.
  auto config = testing::smoke_config();
  config.apply_override("model.embodiments.dog={wrist_cameras: 0}");
  expect_error([&] { ModelConfig::from_config(config); }, {"model.embodiments.dog.proprio_dim"});
}

}  // namespace
}  // namespace egowam::model

namespace egowam::model {
namespace {

// sim-small's stem (base width 8, 64 px) without the max-pool, and with the max-pool and a last
// stride of 1: both end on a 4x4 map; the second runs stages 1-3 at a quarter of the positions.
TEST(VisionStemLayout, MaxPoolWithLastStrideOneKeepsTheMapAtAQuarterOfTheStagesFlops) {
  auto config = [](bool pool, int64_t last) {
    Config c = Config::load("sim-small");
    c.apply_override(std::string("model.vision.max_pool=") + (pool ? "true" : "false"));
    c.apply_override("model.vision.last_stride=" + std::to_string(last));
    return ModelConfig::from_config(c);
  };
  const ModelConfig fine = config(false, 2), pooled = config(true, 1);
  for (const auto* m : {&fine, &pooled}) {
    VisionStemOptions o(m->vision.base_width, m->vision.tokens, m->trunk.width);
    o.groups(m->vision.groups).max_pool(m->vision.max_pool).last_stride(m->vision.last_stride);
    VisionStem stem(o);
    torch::NoGradGuard no_grad;
    EXPECT_EQ(stem->features(torch::rand({2, 3, 64, 64})).sizes(), (std::vector<int64_t>{2, 64, 4, 4}));
  }
  // Hand count (2 FLOPs per multiply-add) of stages 1-3 at the fine map's sizes: stage 1 at
  // 32x32, four 3x3 8->8 convs; stages 2 and 3 at 16x16 and 8x8, each a 3x3 c->2c, three 3x3
  // 2c->2c and a 1x1 c->2c projection. The pooled stem does them at a quarter of the positions;
  // its conv1, stage 4 and the tokeniser cost the same.
  const double stage1 = 4 * 2.0 * 8 * 8 * 9 * 32 * 32;
  auto stage = [](double c, double hw) { return 2 * c * 2 * c * 9 * hw + 3 * 2 * 2 * c * 2 * c * 9 * hw + 2 * c * 2 * c * hw; };
  const double stages = stage1 + stage(8, 16 * 16) + stage(16, 8 * 8);
  EXPECT_DOUBLE_EQ(vision_stem_flops(fine, 64, 64) - vision_stem_flops(pooled, 64, 64), 0.75 * stages);
  EXPECT_THROW(config(true, 3), Error);
}

}  // namespace
}  // namespace egowam::model

namespace egowam::model {
namespace {

// Every bench figure is a median over a count: zero counts are one-line errors, not a crash
// (--steps 0 segfaulted).
TEST(ModelBench, EmptyCountsAreOneLineErrors) {
  const Config config = Config::load("smoke");
  auto message = [&](void (*edit)(ModelBenchOptions&)) {
    ModelBenchOptions o;
    edit(o);
    try {
      run_model_bench(config, "smoke", o);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([](ModelBenchOptions& o) { o.train_steps = 0; }), "bench model: --steps = 0, expected at least 1");
  EXPECT_EQ(message([](ModelBenchOptions& o) { o.latency_iters = 0; }),
            "bench model: --latency-iters = 0, expected at least 1");
  EXPECT_EQ(message([](ModelBenchOptions& o) { o.batch = -1; }), "bench model: --batch = -1, expected at least 1");
  EXPECT_EQ(message([](ModelBenchOptions& o) { o.euler_steps = 0; }), "bench model: --euler-steps = 0, expected at least 1");
}

// --draws generator benches the trunk's dropout from the device's generator: the batches lose
// their per-sample seeds, so the auto shards (which need them where the trunk drops out) are one.
TEST(ModelBench, GeneratorDrawsDropTheSeedsAndTheShards) {
  Config config = Config::load("smoke");
  config.apply_override("model.trunk.dropout=0.1");
  ModelBenchOptions o;
  o.threads = 2;
  o.batch = 2;
  o.train_steps = 1;
  o.warmup_steps = 0;
  o.latency_iters = 1;
  const auto per_sample = run_model_bench(config, "smoke", o);
  EXPECT_EQ(per_sample.draws, "per-sample");
  EXPECT_EQ(per_sample.shards, 2);
  o.draws = "generator";
  const auto generator = run_model_bench(config, "smoke", o);
  EXPECT_EQ(generator.draws, "generator");
  EXPECT_EQ(generator.shards, 1);
  o.shards = 2;
  EXPECT_EQ(egowam::testing::error_of([&] { run_model_bench(config, "smoke", o); }),
            "bench model: --shards 2 with --draws generator: shards need per-sample draws (model/draws.h)");
  o.shards = 0;
  o.draws = "bogus";
  EXPECT_EQ(egowam::testing::error_of([&] { run_model_bench(config, "smoke", o); }),
            "bench model: --draws 'bogus' (per-sample | generator)");
}

}  // namespace
}  // namespace egowam::model
