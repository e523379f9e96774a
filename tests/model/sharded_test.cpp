// WamImpl::backward_sharded: slices of a step side by side give the whole batch's gradients and
// terms, the same bits every run, and refuse what they cannot split; run_side_by_side's tasks
// really run at once.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <chrono>
#include <set>
#include <stdexcept>
#include <thread>

#include "egowam/core/error.h"
#include "egowam/model/parallel.h"
#include "egowam/model/wam.h"
#include "egowam/model/world_heads/registry.h"
#include "fixture.h"

namespace egowam::model {
namespace {

using testing::max_rel;
using testing::ThreadsScope;

using testing::batch_with_draws;
using testing::gradients;
using testing::zero_gradients;

using testing::ModelTest;

class ShardedStep : public ModelTest, public ::testing::WithParamInterface<std::string> {};

void check_against_the_whole_batch(const std::string& label, const ModelConfig& m, double tolerance);

// 4 robot and 6 human samples in 2 shards, a world target valid for 3 of the robot's samples
// only (so the shards' world normalisers differ and must be averaged), on two threads. Against
// the whole batch the gradients agree within 1e-4 of each tensor's largest: the whole batch's own
// gradients move by 1.4-3.0e-5 between one and two threads (the kernels' rounding), and the
// shards' by 1.1-4.0e-5; the halves taken in turn give the shards' gradients to 1e-6.
TEST_P(ShardedStep, GivesTheWholeBatchsGradientsAndTerms) {
  check_against_the_whole_batch(GetParam(), testing::smoke_model(GetParam()), 1e-4);
}

// The paper trunk drops out (model.trunk.dropout 0.1, drop_path 0.1): with the samples' own
// seeds (model/draws.h) the shards drop out what the whole batch does, so the same holds.
TEST_F(ModelTest, ShardedStepWithTrunkDropoutGivesTheWholeBatchsGradients) {
  auto config = testing::smoke_config("flow3d");
  config.apply_overrides({"model.trunk.dropout=0.1", "model.trunk.drop_path=0.3"});
  const auto m = ModelConfig::from_config(config);
  check_against_the_whole_batch("flow3d with dropout", m, 1e-4);
  // Not vacuous: the trunk does drop out in training.
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 4), batch_with_draws(m, "human", 6)};
  torch::NoGradGuard no_grad;
  const double trained = wam->loss(batches).at("total").item<double>();
  wam->eval();
  EXPECT_NE(trained, wam->loss(batches).at("total").item<double>());
}

void check_against_the_whole_batch(const std::string& label, const ModelConfig& m, double tolerance) {
  SCOPED_TRACE(label);
  ThreadsScope threads(2);
  seed_torch(7);
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 4), batch_with_draws(m, "human", 6)};
  if (batches[0].world.target.defined()) batches[0].world.valid = torch::tensor({1, 0, 1, 1}, torch::kBool);
  zero_gradients(wam);
  auto whole = wam->loss(batches);
  whole.at("total").backward();
  const auto reference = gradients(wam);

  ASSERT_EQ(wam->shard_refusal(batches, 2), "");
  auto sharded = [&] {
    zero_gradients(wam);
    auto terms = wam->backward_sharded(batches, 2);
    return std::make_pair(terms, gradients(wam));
  };
  const auto [terms, grads] = sharded();
  ASSERT_EQ(grads.size(), reference.size());
  for (size_t i = 0; i < grads.size(); ++i) {
    if (reference[i].abs().max().item<double>() == 0) {
      EXPECT_EQ(grads[i].abs().max().item<double>(), 0) << i;
      continue;
    }
    EXPECT_LT(max_rel(grads[i], reference[i]), tolerance) << "parameter " << i;
  }
  // The same decomposition in turn on this thread, each half with the mean of the halves'
  // world normalisers (as the shards pass it to each other), gives the shards' gradients: what
  // differs from the whole batch is the kernels' rounding at another batch size and thread count.
  {
    ThreadsScope one(1);
    std::vector<std::vector<EmbodimentBatch>> halves(2);
    for (int s = 0; s < 2; ++s)
      halves[s] = {slice_batch(batches[0], 2 * s, 2), slice_batch(batches[1], 3 * s, 3)};
    double normaliser_sum = 0;
    wam->set_rank_mean([&](double v) { normaliser_sum += v; return v; });
    for (const auto& half : halves) (void)wam->loss(half);
    wam->set_rank_mean([&](double) { return normaliser_sum / 2; });
    zero_gradients(wam);
    for (const auto& half : halves) (wam->loss(half).at("total") / 2.0).backward();
    wam->set_rank_mean({});
    const auto in_turn = gradients(wam);
    for (size_t i = 0; i < grads.size(); ++i)
      EXPECT_LT((grads[i] - in_turn[i]).abs().max().item<double>(), 1e-6 * (1 + in_turn[i].abs().max().item<double>()))
          << "parameter " << i;
  }
  // The whole batch's terms; world/<emb> alone is each shard's own mean over its valid samples.
  for (const std::string name : {"total", "action", "action/robot", "action/human", "total/robot", "total/human"}) {
    ASSERT_TRUE(terms.count(name)) << name;
    EXPECT_FALSE(terms.at(name).requires_grad()) << name;
    EXPECT_NEAR(terms.at(name).item<double>(), whole.at(name).item<double>(), tolerance) << name;
  }
  if (whole.count("world")) {
    EXPECT_NEAR(terms.at("world").item<double>(), whole.at("world").item<double>(), tolerance);
  }
  // The same bits every run: the shards' gradients are added in shard order.
  const auto again = sharded().second;
  for (size_t i = 0; i < grads.size(); ++i) EXPECT_TRUE(torch::equal(again[i], grads[i])) << i;
  // One shard is loss() and its backward.
  zero_gradients(wam);
  (void)wam->backward_sharded(batches, 1);
  const auto one = gradients(wam);
  for (size_t i = 0; i < one.size(); ++i) EXPECT_TRUE(torch::equal(one[i], reference[i])) << i;
}

INSTANTIATE_TEST_SUITE_P(Heads, ShardedStep, ::testing::ValuesIn(world_head_names()));

// Four shards on four threads finish in any order; their gradients are added in shard order, so
// every run gives the same bits. (The world normaliser's mean is summed in shard order too, but
// this head's per-shard values are whole numbers, whose sum is exact in any order: a mutation that
// sums in arrival order passes here.)
TEST_F(ModelTest, FourShardsRepeatBitForBit) {
  ThreadsScope threads(4);
  auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 4), batch_with_draws(m, "human", 4)};
  batches[0].world.valid = torch::tensor({1, 0, 1, 1}, torch::kBool);
  ASSERT_EQ(wam->shard_refusal(batches, 4), "");
  std::vector<torch::Tensor> first;
  double first_total = 0;
  for (int run = 0; run < 4; ++run) {
    zero_gradients(wam);
    const double total = wam->backward_sharded(batches, 4).at("total").item<double>();
    const auto grads = gradients(wam);
    if (run == 0) {
      first = grads;
      first_total = total;
      continue;
    }
    EXPECT_EQ(total, first_total) << "run " << run;
    for (size_t i = 0; i < grads.size(); ++i) EXPECT_TRUE(torch::equal(grads[i], first[i])) << "run " << run << ", parameter " << i;
  }
}

TEST_F(ModelTest, ShardedStepRefusesWhatItCannotSplit) {
  ThreadsScope threads(2);
  auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 4), batch_with_draws(m, "human", 2)};
  EXPECT_EQ(wam->shard_refusal(batches, 2), "");
  EXPECT_EQ(wam->auto_shards(batches, 2), 2);  // the smoke stems are small
  EXPECT_EQ(wam->auto_shards(batches, 1), 1);
  EXPECT_NE(wam->shard_refusal(batches, 4).find("does not split into 4 shards"), std::string::npos)
      << wam->shard_refusal(batches, 4);
  EXPECT_EQ(wam->auto_shards(batches, 4), 1);  // 2 human samples do not split 4 ways
  try {
    wam->backward_sharded(batches, 3);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the batch of 4 'robot' samples does not split into 3 shards"),
              std::string::npos)
        << e.what();
  }
  auto no_draws = batches;
  no_draws[1].flow_eps = torch::Tensor();
  EXPECT_NE(wam->shard_refusal(no_draws, 2).find("'human' batch carries no flow-matching draws"), std::string::npos);
  EXPECT_EQ(wam->auto_shards(no_draws, 2), 1);
  auto no_seeds = batches;
  no_seeds[0].world.seeds = torch::Tensor();
  EXPECT_NE(wam->shard_refusal(no_seeds, 2), "");
  {
    torch::NoGradGuard no_grad;
    EXPECT_EQ(wam->shard_refusal(batches, 2), "autograd is off");
  }
  EXPECT_NE(wam->shard_refusal(batches, 0).find("at least 1"), std::string::npos);
  auto config = testing::smoke_config("flow3d");
  config.apply_override("model.trunk.dropout=0.1");
  Wam dropout(ModelConfig::from_config(config));
  dropout->train();
  EXPECT_EQ(dropout->shard_refusal(batches, 2), "");  // the batches carry per-sample seeds
  auto unseeded = batches;
  unseeded[1].seeds = torch::Tensor();
  EXPECT_NE(dropout->shard_refusal(unseeded, 2).find("'human' batch carries no per-sample seeds for model.trunk.dropout"),
            std::string::npos)
      << dropout->shard_refusal(unseeded, 2);
  EXPECT_EQ(wam->shard_refusal(unseeded, 2), "");  // a trunk that draws nothing needs none
}

// The compare table's small config (the paper's ResNet-18 stems at 64 px, 0.32 GFLOP an image)
// trains slower in shards (0.61 -> 0.71 s a step, session 22), so auto takes one, though the step
// could be split.
TEST_F(ModelTest, AutoShardsKeepLargeStemsWhole) {
  ThreadsScope threads(2);
  Config config = Config::load("paper");
  config.apply_overrides({"model.image_size=[64, 64]", "model.trunk.width=128", "model.trunk.depth=4",
                          "model.action_head.width=128", "model.world.head=none"});
  const auto m = ModelConfig::from_config(config);
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 2, 64), batch_with_draws(m, "human", 2, 64)};
  EXPECT_EQ(wam->shard_refusal(batches, 2), "");
  EXPECT_EQ(wam->auto_shards(batches, 2), 1);
}

// A failure in one shard (here the ranks' mean, which the last shard in calls) is the error
// reported, not the abort it causes in the other shard, and nothing is left waiting.
TEST_F(ModelTest, ShardedStepReportsTheFailingShardsError) {
  ThreadsScope threads(2);
  auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  std::vector<EmbodimentBatch> batches{batch_with_draws(m, "robot", 4), batch_with_draws(m, "human", 2)};
  wam->set_rank_mean([](double) -> double { throw Error("rank 1 left the group"); });
  for (int round = 0; round < 5; ++round) {
    try {
      wam->backward_sharded(batches, 2);
      FAIL() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), "rank 1 left the group");
    }
  }
}

// The tasks run at once, each on its own thread, even with one intra-op thread: two tasks that
// wait for each other finish (run_concurrently would run them one after the other here).
TEST_F(ModelTest, SideBySideTasksRunAtOnceAndRethrow) {
  ThreadsScope threads(1);
  std::atomic<int> arrived{0};
  std::vector<std::thread::id> ids(2);
  std::vector<int> omp_threads(2, 0);
  auto meet = [&](int i) {
    ids[static_cast<size_t>(i)] = std::this_thread::get_id();
    omp_threads[static_cast<size_t>(i)] = at::get_num_threads();
    ++arrived;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (arrived < 2) {
      if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("the other task never ran");
      std::this_thread::yield();
    }
  };
  run_side_by_side({[&] { meet(0); }, [&] { meet(1); }});
  EXPECT_NE(ids[0], ids[1]);
  EXPECT_EQ(omp_threads, (std::vector<int>{1, 1}));
  EXPECT_THROW(run_side_by_side({[] {}, [] { throw std::runtime_error("second"); }}), std::runtime_error);
}

}  // namespace
}  // namespace egowam::model
