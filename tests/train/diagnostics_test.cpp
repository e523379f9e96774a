// The trainer's transfer diagnostics and weights checksum (src/train/diagnostics.h).
#include "train/diagnostics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../model/fixture.h"
#include "egowam/train/trainer.h"

namespace egowam::train {
namespace {

using model::testing::batch_with_draws;
using model::testing::smoke_model;

class DiagnosticsTest : public model::testing::ModelTest {};

// Two embodiments and a world head: a norm per embodiment and group, the shared groups'
// cosines in [-1, 1], and the action and world terms over the encoder; the graph survives for
// the step's own backward.
TEST_F(DiagnosticsTest, GradientNormsAndCosinesPerGroup) {
  const auto m = smoke_model("flow3d");
  model::Wam wam(m, /*with_world_head=*/true);
  const std::vector<model::EmbodimentBatch> batches{batch_with_draws(m, "robot", 3), batch_with_draws(m, "human", 3)};
  const auto terms = wam->loss(batches);
  const auto d = transfer_diagnostics(*wam, terms, {"robot", "human"});
  for (const std::string e : {"robot", "human"})
    for (const auto& g : kGradGroups) ASSERT_TRUE(d.count("grad/" + e + "/" + g)) << e << " " << g;
  EXPECT_GT(d.at("grad/robot/trunk"), 0);
  EXPECT_GT(d.at("grad/human/trunk"), 0);
  EXPECT_EQ(d.at("grad/human/wrist_stems"), 0) << "the human has no wrist cameras";
  ASSERT_TRUE(d.count("grad_cos/shared"));
  EXPECT_LE(std::abs(d.at("grad_cos/shared")), 1.0 + 1e-9);
  for (const auto& g : encoder_grad_groups()) {
    ASSERT_TRUE(d.count("grad_term/action/" + g)) << g;
    ASSERT_TRUE(d.count("grad_term/world/" + g)) << g;
  }
  EXPECT_GT(d.at("grad_term/world/trunk"), 0) << "the world head's loss reaches the trunk";
  EXPECT_NO_THROW(terms.at("total").backward());
}

// Equal weights, equal checksums; one weight moved, another checksum.
TEST_F(DiagnosticsTest, TheChecksumFollowsTheWeights) {
  const auto m = smoke_model("none");
  model::Wam wam(m, false);
  const double before = weights_checksum(*wam);
  EXPECT_EQ(weights_checksum(*wam), before);
  {
    torch::NoGradGuard no_grad;
    wam->parameters().front().view(-1)[0].add_(0.5);
  }
  EXPECT_NE(weights_checksum(*wam), before);
}

}  // namespace
}  // namespace egowam::train
