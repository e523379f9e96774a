#include "egowam/model/action_head.h"

#include <gtest/gtest.h>

#include "fixture.h"

namespace egowam::model {
namespace {

using testing::ModelTest;

TEST_F(ModelTest, BetaTauMatchesBeta15_1) {
  const double tau_min = 0.001;
  auto tau = sample_beta_tau(200000, tau_min, torch::TensorOptions().dtype(torch::kDouble));
  EXPECT_GE(tau.min().item<double>(), tau_min);
  EXPECT_LE(tau.max().item<double>(), 1.0);
  // Beta(1.5, 1): mean 0.6, CDF x^1.5 (so P(x < 0.5) = 0.354), before scaling into [tau_min, 1].
  auto x = (tau - tau_min) / (1 - tau_min);
  EXPECT_NEAR(x.mean().item<double>(), 0.6, 0.005);
  EXPECT_NEAR((x < 0.5).to(torch::kDouble).mean().item<double>(), std::pow(0.5, 1.5), 0.005);
}

TEST_F(ModelTest, ActionHeadShapesAndEuler) {
  ActionHead head(ActionHeadOptions(14, 10, 32, 24).depth(1).heads(2));
  auto context = torch::randn({3, 4, 24});  // [B, n_a, Dc]
  auto noise = torch::randn({3, 10, 14});
  EXPECT_EQ(head->loss(torch::rand({3, 10, 14}), context).sizes(), (std::vector<int64_t>{3}));
  torch::NoGradGuard no_grad;
  auto sampled = head->sample(context, noise, 4);
  ASSERT_EQ(sampled.sizes(), noise.sizes());
  // The sampler is Euler from tau = 1 down to 0: x <- x - dt v(x, tau).
  auto x = noise.clone();
  for (double tau : {1.0, 0.75, 0.5, 0.25}) x = x - 0.25 * head->forward(x, torch::full({3}, tau), context);
  EXPECT_TRUE(torch::allclose(sampled, x, 1e-5, 1e-6));
}

TEST_F(ModelTest, ActionLossIsVelocityRegression) {
  // Same seed -> same tau and eps draws; the loss must equal |v - (eps - a)|^2 on x_tau = tau eps + (1 - tau) a.
  ActionHead head(ActionHeadOptions(6, 5, 16, 16).depth(1).heads(2));
  auto actions = torch::rand({4, 5, 6});
  auto context = torch::randn({4, 3, 16});
  torch::NoGradGuard no_grad;
  torch::manual_seed(7);
  auto loss = head->loss(actions, context);
  torch::manual_seed(7);
  auto tau = sample_beta_tau(4, 0.001, actions.options());
  auto eps = torch::randn_like(actions);
  auto t = tau.view({4, 1, 1});
  auto v = head->forward(t * eps + (1 - t) * actions, tau, context);
  EXPECT_TRUE(torch::allclose(loss, (v - (eps - actions)).pow(2).mean({1, 2}), 1e-5, 1e-6));
}

// The loader's per-sample draws (u -> tau, eps) replace the global generator's: the loss is a
// function of them alone, whatever the generator's state.
TEST_F(ModelTest, ActionLossUsesTheGivenDraws) {
  ActionHead head(ActionHeadOptions(6, 5, 16, 16).depth(1).heads(2));
  auto actions = torch::rand({4, 5, 6});
  auto context = torch::randn({4, 3, 16});
  auto u = torch::rand({4}), eps = torch::randn({4, 5, 6});
  torch::NoGradGuard no_grad;
  torch::manual_seed(1);
  auto a = head->loss(actions, context, {}, u, eps);
  torch::manual_seed(2);
  auto b = head->loss(actions, context, {}, u, eps);
  EXPECT_TRUE(torch::equal(a, b));
  auto tau = 0.001 + (1 - 0.001) * torch::pow(u, 1.0 / 1.5);
  auto t = tau.view({4, 1, 1});
  auto v = head->forward(t * eps + (1 - t) * actions, tau, context);
  EXPECT_TRUE(torch::allclose(a, (v - (eps - actions)).pow(2).mean({1, 2}), 1e-5, 1e-6));
  EXPECT_THROW(head->loss(actions, context, {}, torch::rand({3}), eps), c10::Error);
}

// sample() computes each block's cross-attention keys and values once; the cached forward is
// the plain one.
TEST_F(ModelTest, CachedKeysAndValuesGiveThePlainForward) {
  ActionHead head(ActionHeadOptions(6, 5, 16, 24).depth(2).heads(4));
  auto context = torch::randn({2, 7, 24}), x = torch::randn({2, 5, 6}), tau = torch::rand({2});
  torch::NoGradGuard no_grad;
  const auto kv = head->keys_values(context);
  ASSERT_EQ(kv.size(), 2u);
  EXPECT_EQ(kv[0].k.sizes(), (std::vector<int64_t>{2, 4, 7, 4}));  // [B, h, M, dh]
  EXPECT_TRUE(torch::allclose(head->forward(x, tau, kv), head->forward(x, tau, context), 1e-6, 1e-7));
  // Another context gives other actions: the cache is of this context.
  EXPECT_FALSE(torch::allclose(head->forward(x, tau, head->keys_values(torch::randn({2, 7, 24}))),
                               head->forward(x, tau, context), 1e-3, 1e-3));
}

}  // namespace
}  // namespace egowam::model
