#include "egowam/data/quantile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "egowam/core/error.h"

namespace egowam::data {
namespace {

// Rows [n, dims] (dims >= 4) with outliers, duplicates and a constant column.
std::vector<float> make_rows(int64_t n, int dims, uint32_t seed) {
  EXPECT_GE(dims, 4);
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<float> rows(n * dims);
  for (int64_t r = 0; r < n; ++r) {
    float* row = &rows[r * dims];
    // 0: normal with 2% huge outliers on both sides.
    const float u = uniform(rng);
    row[0] = u < 0.01f ? -1e6f * uniform(rng) : u > 0.99f ? 1e7f * uniform(rng) : normal(rng);
    // 1: half exact zeros (a gripper-like dimension), half uniform.
    row[1] = uniform(rng) < 0.5f ? 0.0f : uniform(rng);
    // 2: constant.
    row[2] = 3.25f;
    // 3: few distinct values.
    row[3] = static_cast<float>(static_cast<int>(uniform(rng) * 4));
    for (int d = 4; d < dims; ++d) row[d] = 1e-3f * normal(rng) + d;
  }
  return rows;
}

std::vector<float> column(const std::vector<float>& rows, int dims, int d) {
  std::vector<float> out;
  for (size_t r = 0; r < rows.size() / dims; ++r) out.push_back(rows[r * dims + d]);
  return out;
}

RowSource blocks_of(const std::vector<float>& rows, int dims, int64_t block) {
  return [&rows, dims, block](const RowVisitor& visit) {
    const int64_t n = static_cast<int64_t>(rows.size()) / dims;
    for (int64_t r = 0; r < n; r += block) visit(&rows[r * dims], std::min(block, n - r));
  };
}

TEST(ExactQuantiles, MatchesBruteForcePercentileWithOutliers) {
  const int dims = 6;
  const auto rows = make_rows(20011, dims, 7);
  const std::vector<double> qs = {0.0, 0.01, 0.5, 0.99, 1.0};
  // Few bins and a small buffer force several histogram passes.
  for (QuantileOptions options : {QuantileOptions{8, 64}, QuantileOptions{4096, int64_t{1} << 22},
                                  QuantileOptions{2, 1}}) {
    int passes = 0;
    const auto got = exact_quantiles(blocks_of(rows, dims, 1000), dims, qs, options, &passes);
    for (int d = 0; d < dims; ++d) {
      for (size_t q = 0; q < qs.size(); ++q) {
        EXPECT_DOUBLE_EQ(got[q][d], percentile_linear(column(rows, dims, d), qs[q]))
            << "dim " << d << " q " << qs[q] << " bins " << options.bins;
      }
    }
    if (options.bins == 8) {
      EXPECT_GE(passes, 3);
    }
    if (options.bins == 4096) {
      EXPECT_LE(passes, 4);
    }
  }
}

TEST(ExactQuantiles, BruteForceReferenceKnownValues) {
  // numpy.percentile([1, 2, 3, 4], 10) = 1.3; ([5], 99) = 5.
  EXPECT_DOUBLE_EQ(percentile_linear({4, 1, 3, 2}, 0.1), 1.3);
  EXPECT_DOUBLE_EQ(percentile_linear({5}, 0.99), 5.0);
  EXPECT_DOUBLE_EQ(percentile_linear({0, 10}, 0.99), 9.9);
}

TEST(ExactQuantiles, SingleRowAndOrderIndependence) {
  const std::vector<float> one = {1.5f, -2.0f};
  const auto got = exact_quantiles(blocks_of(one, 2, 1), 2, {0.01, 0.99});
  EXPECT_DOUBLE_EQ(got[0][0], 1.5);
  EXPECT_DOUBLE_EQ(got[1][1], -2.0);
  // A source that gives the rows in a different order each pass gives the same answer.
  auto rows = make_rows(5000, 4, 3);
  int pass = 0;
  RowSource shuffled = [&](const RowVisitor& visit) {
    std::vector<int64_t> order(5000);
    for (int64_t i = 0; i < 5000; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937(++pass));
    for (int64_t i : order) visit(&rows[i * 4], 1);
  };
  const auto a = exact_quantiles(shuffled, 4, {0.01, 0.99}, QuantileOptions{4, 16});
  for (int d = 0; d < 4; ++d) EXPECT_DOUBLE_EQ(a[1][d], percentile_linear(column(rows, 4, d), 0.99)) << d;
}

TEST(ExactQuantiles, BadSourcesAreErrors) {
  std::vector<float> rows = {1, 2, NAN, 4};
  EXPECT_THROW(exact_quantiles(blocks_of(rows, 1, 2), 1, {0.5}), Error);
  const std::vector<float> none;
  EXPECT_THROW(exact_quantiles(blocks_of(none, 1, 2), 1, {0.5}), Error);
  // A source that changes between passes is detected.
  int pass = 0;
  std::vector<float> many(1000);
  for (int i = 0; i < 1000; ++i) many[i] = static_cast<float>((i * 37) % 101);
  RowSource shrinking = [&](const RowVisitor& visit) { visit(many.data(), 1000 - 10 * pass++); };
  EXPECT_THROW(exact_quantiles(shrinking, 1, {0.5}, QuantileOptions{4, 8}), Error);
  EXPECT_THROW(ExactQuantiles(1, {1.5}), Error);
}

}  // namespace
}  // namespace egowam::data
