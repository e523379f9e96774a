// Overfitting one fixed batch (its images, targets and its noise/tau draws: the RNG is
// re-seeded before every step) drives each head's loss below 20 % of its start.
#include <gtest/gtest.h>

#include "egowam/model/wam.h"
#include "fixture.h"

namespace egowam::model {
namespace {

class Overfit : public testing::ModelTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(Overfit, FixedBatchLossDrops) {
  const std::string head = GetParam();
  auto m = testing::smoke_model(head);
  Wam wam(m);
  auto robot = testing::random_batch(m, "robot", 3);
  auto human = testing::random_batch(m, "human", 3);
  const std::string term = head == "none" ? "action" : "world";
  torch::optim::AdamW optimizer(wam->parameters(), torch::optim::AdamWOptions(2e-3).weight_decay(0.0));
  double first = 0, last = 0;
  const int steps = 100;
  for (int step = 0; step < steps; ++step) {
    torch::manual_seed(99);
    auto terms = wam->loss({robot, human});
    if (step == 0) first = terms[term].item<double>();
    last = terms[term].item<double>();
    optimizer.zero_grad();
    terms["total"].backward();
    optimizer.step();
  }
  EXPECT_LT(last, 0.2 * first) << head << ": " << term << " loss " << first << " -> " << last;
}

// Every registered head, so a new one is tested without listing it here.
INSTANTIATE_TEST_SUITE_P(Heads, Overfit, ::testing::ValuesIn(world_head_names()));

}  // namespace
}  // namespace egowam::model
