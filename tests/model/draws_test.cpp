// model/draws.h: per-sample dropout and drop-path masks depend on each sample's seed and the
// draw site alone (not on the batch around it or the global generator), drop at the rate asked,
// and pass gradients through the kept elements only.
#include "egowam/model/draws.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>

#include "egowam/core/runtime.h"
#include "egowam/model/block.h"
#include "egowam/model/trunk.h"

namespace egowam::model {
namespace {

torch::Tensor some_seeds(int64_t n) { return torch::arange(n, torch::kInt64) * 7919 + 123456789; }

TEST(SampleDraws, ARowsMaskDependsOnItsSeedAndSiteAlone) {
  const auto x = torch::randn({6, 5, 33});  // an odd row length: the last element of a row's pair
  const auto seeds = some_seeds(6);
  const auto whole = sample_dropout(x, 0.3, true, seeds, 11);
  // Rows [0, 2) and [2, 6) on their own drop what they drop in the whole batch.
  const auto parts = torch::cat({sample_dropout(x.narrow(0, 0, 2), 0.3, true, seeds.narrow(0, 0, 2), 11),
                                 sample_dropout(x.narrow(0, 2, 4), 0.3, true, seeds.narrow(0, 2, 4), 11)});
  EXPECT_TRUE(torch::equal(whole, parts));
  EXPECT_TRUE(torch::equal(whole, sample_dropout(x, 0.3, true, seeds, 11)));  // the same every call
  EXPECT_FALSE(torch::equal(whole, sample_dropout(x, 0.3, true, seeds, 12)));  // another site
  EXPECT_FALSE(torch::equal(whole, sample_dropout(x, 0.3, true, seeds + 1, 11)));  // other seeds
  // Two samples with the same seed drop the same elements; rows of different seeds do not.
  const auto twice = sample_dropout(torch::ones({2, 400}), 0.5, true, torch::full({2}, int64_t{42}), 0);
  EXPECT_TRUE(torch::equal(twice[0], twice[1]));
  const auto apart = sample_dropout(torch::ones({2, 400}), 0.5, true, some_seeds(2), 0);
  EXPECT_FALSE(torch::equal(apart[0], apart[1]));
  // The global generator is left alone.
  seed_torch(5);
  const auto expected = torch::rand({4});
  seed_torch(5);
  (void)sample_dropout(x, 0.3, true, seeds, 11);
  (void)sample_drop_path(x, 0.3, true, seeds, 11);
  EXPECT_TRUE(torch::equal(torch::rand({4}), expected));
}

TEST(SampleDraws, DropAtTheRateAskedAndScaleTheRest) {
  const double p = 0.3;
  const auto y = sample_dropout(torch::ones({4, 256, 256}), p, true, some_seeds(4), 3);
  const auto dropped = (y == 0).to(torch::kDouble).mean().item<double>();
  EXPECT_NEAR(dropped, p, 0.005);  // 262144 elements: the binomial's sd is 0.0009
  const float kept = static_cast<float>(1.0 / (1.0 - p));
  EXPECT_TRUE(((y == 0) | (y == kept)).all().item<bool>());
  for (int64_t b = 0; b < 4; ++b) EXPECT_NEAR((y[b] == 0).to(torch::kDouble).mean().item<double>(), p, 0.01) << b;
  // Drop-path: whole samples, at the rate asked.
  const auto paths = sample_drop_path(torch::ones({4000, 3, 2}), p, true, some_seeds(4000), 3);
  const auto per_sample = paths.select(2, 0).select(1, 0);  // [4000]
  EXPECT_TRUE(torch::equal(paths, per_sample.view({4000, 1, 1}).expand({4000, 3, 2})));
  EXPECT_NEAR((per_sample == 0).to(torch::kDouble).mean().item<double>(), p, 0.03);  // sd 0.007
  EXPECT_TRUE(((per_sample == 0) | (per_sample == kept)).all().item<bool>());
  // Outside training, or with p = 0, nothing is drawn: the input itself.
  const auto x = torch::randn({3, 4});
  EXPECT_TRUE(sample_dropout(x, p, false, some_seeds(3), 0).is_same(x));
  EXPECT_TRUE(sample_dropout(x, 0.0, true, some_seeds(3), 0).is_same(x));
  EXPECT_TRUE(sample_drop_path(x, p, false, some_seeds(3), 0).is_same(x));
}

TEST(SampleDraws, GradientsPassTheKeptElementsOnly) {
  auto x = torch::randn({3, 50}).requires_grad_();
  const auto seeds = some_seeds(3);
  const auto y = sample_dropout(x, 0.4, true, seeds, 9);
  y.sum().backward();
  const auto mask = sample_dropout(torch::ones({3, 50}), 0.4, true, seeds, 9);
  EXPECT_TRUE(torch::allclose(x.grad(), mask));
  EXPECT_TRUE(torch::allclose(y, x.detach() * mask));
}

TEST(SampleDraws, SeedsOfTheWrongShapeAreAnError) {
  const auto x = torch::randn({3, 4});
  EXPECT_THROW(sample_dropout(x, 0.1, true, some_seeds(2), 0), c10::Error);
  EXPECT_THROW(sample_drop_path(x, 0.1, true, some_seeds(4).view({2, 2}), 0), c10::Error);
}

// A GPU draws the masks with int64 tensor ops (keep_mask_by_tensor_ops); run on the CPU they
// give the loop's bits exactly, for odd and even rows, negative and large seeds, any rate.
TEST(SampleDraws, TensorOpsDrawTheLoopsBits) {
  const auto seeds = torch::tensor({int64_t{0}, int64_t{-1}, int64_t{123456789}, std::numeric_limits<int64_t>::min(),
                                    std::numeric_limits<int64_t>::max(), int64_t{-987654321987}},
                                   torch::kInt64);
  for (const int64_t per_row : {1, 2, 33, 1000}) {
    for (const double p : {0.1, 0.5, 0.77}) {
      for (const uint64_t site : {uint64_t{0}, uint64_t{13}}) {
        const auto loop = sample_dropout(torch::ones({6, per_row}), p, true, seeds, site);
        const auto ops = keep_mask_by_tensor_ops(seeds, per_row, 1.0 - p, site, torch::kCPU);
        ASSERT_EQ(ops.scalar_type(), torch::kFloat32);
        EXPECT_TRUE(torch::equal(loop, ops)) << "row of " << per_row << ", p " << p << ", site " << site;
      }
    }
  }
  EXPECT_TRUE(torch::equal(sample_drop_path(torch::ones({6, 1}), 0.4, true, seeds, 5),
                           keep_mask_by_tensor_ops(seeds, 1, 0.6, 5, torch::kCPU)));
  EXPECT_TRUE(torch::equal(keep_mask_by_tensor_ops(seeds, 5, 1.0, 0, torch::kCPU), torch::ones({6, 5})));  // p = 0
  EXPECT_THROW(keep_mask_by_tensor_ops(seeds, 4, 0.0, 0, torch::kCPU), c10::Error);  // p = 1
}

// Blocks fed the same seeds draw apart where their draw sites differ.
TEST(SampleDraws, BlocksOfAnotherDrawSiteDropOtherElements) {
  auto block = [](uint64_t site) {
    seed_torch(4);  // the same weights for every block
    Block b(BlockOptions(16, 2).dropout(0.3).drop_path(0.3).draw_site(site));
    b->train();
    return b;
  };
  const auto x = torch::randn({8, 5, 16});
  const auto seeds = some_seeds(8);
  const auto first = block(0)->forward(x, torch::Tensor(), torch::Tensor(), seeds);
  EXPECT_TRUE(torch::equal(first, block(0)->forward(x, torch::Tensor(), torch::Tensor(), seeds)));
  EXPECT_FALSE(torch::equal(first, block(1)->forward(x, torch::Tensor(), torch::Tensor(), seeds)));
}

// A trunk with dropout and drop-path gives sample b the same read-outs whether it is trained in
// a batch of 4 or of 2 (the linear kernels' rounding aside).
TEST(SampleDraws, ATrunksSamplesDropOutAsInAnyOtherBatch) {
  seed_torch(3);
  Trunk trunk(TrunkOptions(32, 3, 2).dropout(0.2).drop_path(0.5).vision_tokens(4).action_tokens(3).future_tokens(2));
  trunk->train();
  const auto ego = torch::randn({4, 4, 32}), proprio = torch::randn({4, 2, 32});
  const auto seeds = some_seeds(4);
  auto run = [&](int64_t start, int64_t n) {
    return trunk->forward({{TokenGroup::kEgo, ego.narrow(0, start, n)}, {TokenGroup::kProprio, proprio.narrow(0, start, n)}},
                          0, seeds.narrow(0, start, n))
        .action;
  };
  const auto whole = run(0, 4), parts = torch::cat({run(0, 2), run(2, 2)});
  EXPECT_LT((whole - parts).abs().max().item<double>(), 1e-5);
  EXPECT_TRUE(torch::equal(whole, run(0, 4)));
  // Without seeds the global generator draws: another call, other masks.
  auto unseeded = [&] {
    return trunk->forward({{TokenGroup::kEgo, ego}, {TokenGroup::kProprio, proprio}}, 0).action;
  };
  EXPECT_FALSE(torch::equal(unseeded(), unseeded()));
  trunk->eval();
  const auto evaluated = trunk->forward({{TokenGroup::kEgo, ego}, {TokenGroup::kProprio, proprio}}, 0, seeds).action;
  EXPECT_GT((evaluated - whole).abs().max().item<double>(), 1e-3);  // training did drop out
}

}  // namespace
}  // namespace egowam::model
