#include "egowam/model/wam.h"

#include <gtest/gtest.h>

#include "egowam/model/attention.h"
#include "fixture.h"

namespace egowam::model {
namespace {

using testing::ModelTest;

class WamHeads : public ModelTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(WamHeads, OutputShapesPerEmbodiment) {
  auto m = testing::smoke_model(GetParam());
  Wam wam(m);
  auto robot = testing::random_batch(m, "robot", 3);
  auto human = testing::random_batch(m, "human", 2);
  auto terms = wam->loss({robot, human});
  for (const char* key : {"action/robot", "action/human", "action", "total"}) {
    ASSERT_TRUE(terms.count(key)) << key;
    EXPECT_EQ(terms[key].dim(), 0) << key;
    EXPECT_TRUE(std::isfinite(terms[key].item<double>())) << key;
  }
  const bool world = GetParam() != "none";
  EXPECT_EQ(terms.count("world/robot"), world ? 1u : 0u);
  EXPECT_EQ(terms.count("world/human"), world ? 1u : 0u);
  const double lambda = m.world.lambda;
  double expected = terms["action"].item<double>() + (world ? lambda * terms["world"].item<double>() : 0.0);
  EXPECT_NEAR(terms["total"].item<double>(), expected, 1e-5);
  torch::NoGradGuard no_grad;
  for (auto* batch : {&robot, &human}) {
    auto noise = torch::randn({batch->size(), m.chunk_k, m.action_dim});
    EXPECT_EQ(wam->sample_actions(*batch, noise, 3).sizes(), noise.sizes());
    if (world) {
      auto world_noise = torch::randn(batch->world.target.sizes());
      EXPECT_EQ(wam->sample_world(*batch, world_noise, 2).sizes(), batch->world.target.sizes());
      EXPECT_EQ(wam->world_head()->target_shape(batch->size()), batch->world.target.sizes().vec());
    }
  }
}

TEST_P(WamHeads, WorldGradientsReachTrunkAndEgoStemNotActionHead) {
  if (GetParam() == "none") GTEST_SKIP() << "no world head";
  auto m = testing::smoke_model(GetParam());
  Wam wam(m);
  auto terms = wam->loss({testing::random_batch(m, "robot", 2), testing::random_batch(m, "human", 2)});
  terms["world"].backward();
  EXPECT_TRUE(testing::has_gradient(*wam->trunk()));
  EXPECT_TRUE(testing::has_gradient(*wam->ego_stem()));
  EXPECT_TRUE(testing::has_gradient(*wam->world_head()));
  EXPECT_FALSE(testing::has_gradient(*wam->action_head()));
}

TEST_P(WamHeads, InvalidWorldTargetsAreMaskedOut) {
  if (GetParam() == "none") GTEST_SKIP() << "no world head";
  auto m = testing::smoke_model(GetParam());
  Wam wam(m);
  auto human = testing::random_batch(m, "human", 4);
  human.world.target.requires_grad_(true);
  human.world.valid = torch::tensor({1, 0, 1, 0}, torch::kBool);
  auto terms = wam->loss({human});
  terms["world/human"].backward();
  // Invalid samples' targets get no gradient, valid ones do.
  auto grad = human.world.target.grad().flatten(1).abs().sum(1);  // [B]
  EXPECT_GT(grad[0].item<double>(), 0);
  EXPECT_EQ(grad[1].item<double>(), 0);
  EXPECT_GT(grad[2].item<double>(), 0);
  EXPECT_EQ(grad[3].item<double>(), 0);
  // With no valid sample the term is exactly zero.
  human.world.valid = torch::zeros({4}, torch::kBool);
  EXPECT_EQ(wam->loss({human})["world/human"].item<double>(), 0.0);
}

// Every registered head, so a new one is tested without listing it here.
INSTANTIATE_TEST_SUITE_P(Heads, WamHeads, ::testing::ValuesIn(world_head_names()));

TEST_F(ModelTest, HumanBatchLeavesRobotStemsWithoutGradient) {
  auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  auto terms = wam->loss({testing::random_batch(m, "human", 3)});
  terms["total"].backward();
  EXPECT_FALSE(testing::has_gradient(*wam->proprio_stem("robot")));
  EXPECT_FALSE(testing::has_gradient(*wam->wrist_stem("robot")));
  EXPECT_TRUE(testing::has_gradient(*wam->proprio_stem("human")));
  EXPECT_TRUE(testing::has_gradient(*wam->ego_stem()));
  EXPECT_THROW(wam->wrist_stem("human"), Error);
}

TEST_F(ModelTest, SampleWeightingCountsEverySampleEquallyWhateverTheSplit) {
  auto config = testing::smoke_config("flow3d");
  auto m = ModelConfig::from_config(config);
  EXPECT_EQ(m.loss_weighting, LossWeighting::kSample);  // the default
  Wam wam(m);
  auto robot = testing::random_batch(m, "robot", 3);
  auto human = testing::random_batch(m, "human", 1);
  auto terms = wam->loss({robot, human});
  const double r = terms["action/robot"].item<double>(), h = terms["action/human"].item<double>();
  // 3 robot samples and 1 human sample: the human one weighs a quarter, not a half.
  EXPECT_NEAR(terms["action"].item<double>(), (3 * r + 1 * h) / 4, 1e-6);
  // World: a mean over the 4 valid samples of both embodiments.
  const double wr = terms["world/robot"].item<double>(), wh = terms["world/human"].item<double>();
  EXPECT_NEAR(terms["world"].item<double>(), (3 * wr + wh) / 4, 1e-5);
  // The per-embodiment shares add up to the total.
  EXPECT_NEAR(terms["total/robot"].item<double>() + terms["total/human"].item<double>(), terms["total"].item<double>(),
              1e-5);
  EXPECT_NEAR(terms["total/robot"].item<double>(), 0.75 * r + m.world.lambda * 0.75 * wr, 1e-5);

  // The paper's sum of per-embodiment means stays available.
  config.apply_override("model.loss_weighting=embodiment");
  auto paper = ModelConfig::from_config(config);
  EXPECT_EQ(paper.loss_weighting, LossWeighting::kEmbodiment);
  Wam summed(paper);
  auto t = summed->loss({robot, human});
  EXPECT_NEAR(t["action"].item<double>(), t["action/robot"].item<double>() + t["action/human"].item<double>(), 1e-6);
  config.apply_override("model.loss_weighting=per_batch");
  EXPECT_THROW(ModelConfig::from_config(config), Error);
}

TEST_F(ModelTest, ActionMaskRemovesDimensionsFromTheLoss) {
  auto m = testing::smoke_model("none");
  Wam wam(m);
  auto human = testing::random_batch(m, "human", 2);
  auto context = wam->encode(human).action;
  auto& head = wam->action_head();
  const int64_t half = m.action_dim / 2;
  auto mask = torch::ones({2, m.action_dim});
  mask[0].narrow(0, 0, half).zero_();  // sample 0: the left arm is not supervised
  // The same tau and noise draws with and without the mask: the masked loss is the unmasked
  // one less the masked elements' errors (the mean keeps k * d_a in its denominator).
  torch::manual_seed(5);
  auto full = head->loss(human.actions, context);  // [B]
  torch::manual_seed(5);
  auto masked = head->loss(human.actions, context, mask);
  EXPECT_LT(masked[0].item<double>(), full[0].item<double>());
  EXPECT_GT(masked[0].item<double>(), 0);
  EXPECT_DOUBLE_EQ(masked[1].item<double>(), full[1].item<double>());
  // Nothing supervised: no loss.
  torch::manual_seed(5);
  auto none = head->loss(human.actions, context, torch::zeros({2, m.action_dim}));
  EXPECT_EQ(none.abs().sum().item<double>(), 0.0);
  EXPECT_THROW(head->loss(human.actions, context, torch::ones({2, 3})), c10::Error);
  human.action_mask = torch::zeros({2, m.action_dim});
  EXPECT_EQ(wam->loss({human})["action/human"].item<double>(), 0.0);
}

TEST_F(ModelTest, ActionLossWeightScalesOneEmbodimentsTerm) {
  auto config = testing::smoke_config("flow3d");
  config.apply_override("model.embodiments.human.action_loss_weight=0.25");
  config.apply_override("model.loss_weighting=embodiment");
  auto m = ModelConfig::from_config(config);
  Wam wam(m);
  auto terms = wam->loss({testing::random_batch(m, "robot", 3), testing::random_batch(m, "human", 2)});
  EXPECT_NEAR(terms["action"].item<double>(),
              terms["action/robot"].item<double>() + 0.25 * terms["action/human"].item<double>(), 1e-6);
  // The world terms are not weighted.
  EXPECT_NEAR(terms["world"].item<double>(), terms["world/robot"].item<double>() + terms["world/human"].item<double>(),
              1e-6);
  config.apply_override("model.embodiments.human.action_loss_weight=-1");
  try {
    ModelConfig::from_config(config);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.embodiments.human.action_loss_weight"), std::string::npos) << e.what();
  }
}

TEST_F(ModelTest, Flow3dPointMaskExcludesUnknownPoints) {
  auto m = testing::smoke_model("flow3d");
  Wam wam(m);
  auto robot = testing::random_batch(m, "robot", 2);
  robot.world.target.requires_grad_(true);
  robot.world.point_mask = torch::ones({2, robot.world.target.size(1)});
  robot.world.point_mask[0].narrow(0, 0, 5).zero_();
  robot.world.point_mask[1].zero_();  // no known point: the sample drops out
  wam->loss({robot})["world/robot"].backward();
  auto grad = robot.world.target.grad().abs().sum(2);  // [B, M]
  EXPECT_EQ(grad[0].narrow(0, 0, 5).sum().item<double>(), 0);
  EXPECT_GT(grad[0].narrow(0, 5, 5).sum().item<double>(), 0);
  EXPECT_EQ(grad[1].sum().item<double>(), 0);
}

TEST_F(ModelTest, PolicyModeHasNoWorldHeadParameters) {
  auto m = testing::smoke_model("dino");
  Wam full(m), action_only(m, /*with_world_head=*/false);
  const int64_t head = parameter_count(*full, "world_head.");
  EXPECT_GT(head, 0);
  EXPECT_EQ(parameter_count(*action_only, "world_head."), 0);
  EXPECT_EQ(parameter_count(*action_only), parameter_count(*full) - head);
}

// A model without a world head carries no future tokens through its trunk (issue 22: they cost
// trunk compute and nothing reads them); a WAM keeps them in policy mode too, because its action
// tokens attend to them.
TEST_F(ModelTest, OnlyModelsWithAWorldHeadCarryFutureTokens) {
  auto has_future = [](Wam& wam) {
    for (const auto& item : wam->named_parameters(true))
      if (item.key() == "trunk.future_tokens") return true;
    return false;
  };
  auto bc = testing::smoke_model("none");
  auto wam_m = testing::smoke_model("flow3d");
  ASSERT_GT(bc.future_tokens, 0);
  EXPECT_EQ(bc.trunk_future_tokens(), 0);
  EXPECT_EQ(wam_m.trunk_future_tokens(), wam_m.future_tokens);
  Wam bc_model(bc), wam_model(wam_m), wam_policy(wam_m, /*with_world_head=*/false);
  EXPECT_FALSE(has_future(bc_model));
  EXPECT_TRUE(has_future(wam_model));
  EXPECT_TRUE(has_future(wam_policy));
  auto batch = testing::random_batch(bc, "robot", 2);
  auto out = bc_model->encode(batch);
  EXPECT_FALSE(out.future.defined());
  EXPECT_EQ(out.action.size(1), bc.action_tokens);
  EXPECT_EQ(wam_model->encode(batch).future.size(1), wam_m.future_tokens);
  torch::NoGradGuard no_grad;
  auto chunk = bc_model->sample_actions(batch, torch::randn({2, bc.chunk_k, bc.action_dim}), 2);
  EXPECT_TRUE(torch::isfinite(chunk).all().item<bool>());
}

// The few-token attention path (broadcast products) computes what the matmul path computes,
// forward and backward, for self- and cross-attention.
TEST_F(ModelTest, BroadcastAttentionEqualsMatmulAttention) {
  for (const int64_t context : {int64_t{0}, int64_t{24}}) {
    AttentionOptions options(32, 4);
    options.context_width(context);
    Attention broadcast(AttentionOptions(options).broadcast_limit(1 << 20));
    Attention matmul(AttentionOptions(options).broadcast_limit(0));
    {
      torch::NoGradGuard no_grad;
      auto from = broadcast->named_parameters(true);
      for (auto& item : matmul->named_parameters(true)) item.value().copy_(from[item.key()]);
    }
    auto x = torch::randn({3, 7, 32}, torch::requires_grad());
    auto c = context > 0 ? torch::randn({3, 5, context}) : torch::Tensor();
    auto a = broadcast->forward(x, c), b = matmul->forward(x, c);
    EXPECT_TRUE(torch::allclose(a, b, 1e-5, 1e-6)) << "context " << context;
    auto ga = torch::autograd::grad({a.pow(2).sum()}, {x})[0];
    auto gb = torch::autograd::grad({b.pow(2).sum()}, {x})[0];
    EXPECT_TRUE(torch::allclose(ga, gb, 1e-4, 1e-5)) << "context " << context;
    EXPECT_GT(ga.abs().max().item<double>(), 1e-3);  // a real gradient was compared
    EXPECT_GT((a - matmul->forward(x * 1.5, c)).abs().max().item<double>(), 1e-3);  // the inputs matter
  }
}

}  // namespace
}  // namespace egowam::model
