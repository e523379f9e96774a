#include "egowam/analysis/analysis.h"

#include <gtest/gtest.h>

#include <random>

#include "egowam/core/error.h"

namespace egowam::analysis {
namespace {

// Two embodiments of 40 points each; embedding = [progress, 0.01 * noise] + per-embodiment
// offset. `aligned` keeps the same progress-to-embedding map for both embodiments; otherwise the
// second one's first coordinate is unrelated to its progress.
struct Cloud {
  std::vector<double> x;
  std::vector<int64_t> labels;
  std::vector<double> progress;
};
Cloud make_cloud(double offset, bool aligned) {
  Cloud c;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int e = 0; e < 2; ++e)
    for (int i = 0; i < 40; ++i) {
      const double progress = (i + 0.5) / 40.0;
      const double coordinate = (e == 0 || aligned) ? progress : unit(rng);
      c.x.push_back(coordinate + e * offset);
      c.x.push_back(0.01 * unit(rng) + e * offset);
      c.labels.push_back(e);
      c.progress.push_back(progress);
    }
  return c;
}

TEST(EmbodimentAlignment, AnOffsetSeparatesRawNeighboursButNotCentredOnes) {
  const Cloud c = make_cloud(/*offset=*/100.0, /*aligned=*/true);
  const EmbeddingSummary s = embodiment_alignment(c.x, 2, c.labels, c.progress, 5);
  EXPECT_EQ(s.other_fraction, 0.0);  // every raw neighbour is of the same embodiment
  EXPECT_EQ(s.mixing, 0.0);
  // Centred, the two copies interleave: about half of each point's neighbours are the other's,
  // and random labels give 40/79 -> mixing near 1.
  EXPECT_GT(s.centred_mixing, 0.7);
  EXPECT_LT(s.phase_gap, 0.1);  // nearest other-embodiment point is at the same progress
}

TEST(EmbodimentAlignment, UnrelatedProgressGivesAGapNearChance) {
  const Cloud c = make_cloud(/*offset=*/0.0, /*aligned=*/false);
  const EmbeddingSummary s = embodiment_alignment(c.x, 2, c.labels, c.progress, 5);
  EXPECT_GT(s.phase_gap, 0.6);
  EXPECT_LT(s.phase_gap, 1.4);
}

TEST(EmbodimentAlignment, MismatchedSizesAndOneLabelAreErrors) {
  Cloud c = make_cloud(0.0, true);
  EXPECT_THROW(embodiment_alignment(c.x, 3, c.labels, c.progress, 5), Error);
  std::vector<int64_t> one(c.labels.size(), 0);
  EXPECT_THROW(embodiment_alignment(c.x, 2, one, c.progress, 5), Error);
  EXPECT_THROW(embodiment_alignment(c.x, 2, c.labels, c.progress, 100), Error);
}

}  // namespace
}  // namespace egowam::analysis
