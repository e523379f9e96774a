#include "egowam/eval/effects.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "egowam/core/error.h"

namespace egowam::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A draw from the Beta distribution with the given mean and sd (as X / (X + Y) of gammas).
double beta_draw(std::mt19937_64& rng, double mean, double sd) {
  double total = mean * (1 - mean) / (sd * sd) - 1;
  std::gamma_distribution<double> x(mean * total, 1.0), y((1 - mean) * total, 1.0);
  double gx = x(rng), gy = y(rng);
  return gx / (gx + gy);
}

// Two arms over `seeds` x `episodes`, seed rates drawn per arm and seed; with common random
// numbers both arms see the same uniform on an episode (y = u < p), otherwise independent ones.
struct TwoArms {
  SeedOutcomes a, b;
};
TwoArms simulate_arms(std::mt19937_64& rng, int seeds, int episodes, double mean_a, double mean_b, double sd,
                      bool common_random_numbers = true) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  TwoArms out;
  out.a.assign(seeds, std::vector<double>(episodes));
  out.b.assign(seeds, std::vector<double>(episodes));
  for (int s = 0; s < seeds; ++s) {
    double pa = beta_draw(rng, mean_a, sd), pb = beta_draw(rng, mean_b, sd);
    for (int e = 0; e < episodes; ++e) {
      double u = uniform(rng);
      double v = common_random_numbers ? u : uniform(rng);
      out.a[s][e] = u < pa ? 1.0 : 0.0;
      out.b[s][e] = v < pb ? 1.0 : 0.0;
    }
  }
  return out;
}

// One arm: seed rates ~ Beta(mean, sd), outcomes Bernoulli(rate).
SeedOutcomes simulate_arm(std::mt19937_64& rng, int seeds, int episodes, double mean, double sd) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  SeedOutcomes y(seeds, std::vector<double>(episodes));
  for (int s = 0; s < seeds; ++s) {
    double p = beta_draw(rng, mean, sd);
    for (int e = 0; e < episodes; ++e) y[s][e] = uniform(rng) < p ? 1.0 : 0.0;
  }
  return y;
}

TEST(EffectDistributions, StudentTCdfKnownValues) {
  EXPECT_NEAR(student_t_cdf(2.262157, 9), 0.975, 1e-6);
  EXPECT_NEAR(student_t_cdf(-2.262157, 9), 0.025, 1e-6);
  EXPECT_DOUBLE_EQ(student_t_cdf(0, 5), 0.5);
  // One dof is Cauchy; two dof have F(t) = 1/2 + t / (2 sqrt(2 + t^2)).
  EXPECT_NEAR(student_t_cdf(1.7, 1), 0.5 + std::atan(1.7) / kPi, 1e-12);
  EXPECT_NEAR(student_t_cdf(4, 2), 0.5 + 4 / (2 * std::sqrt(18.0)), 1e-12);
  // Many dof approach the normal.
  EXPECT_NEAR(student_t_cdf(1.959964, 1e7), 0.975, 1e-6);
  // Inverse of student_t_quantile.
  EXPECT_NEAR(student_t_cdf(student_t_quantile(0.8, 7), 7), 0.8, 1e-9);
  EXPECT_DOUBLE_EQ(student_t_cdf(std::numeric_limits<double>::infinity(), 3), 1.0);
  EXPECT_THROW(student_t_cdf(1, 0), Error);
}

TEST(EffectDistributions, IncompleteGammaClosedForms) {
  // Both the series (x < a + 1) and the continued fraction (x >= a + 1) branches.
  for (double x : {0.01, 0.5, 1.5, 2.0, 5.0, 30.0}) {
    EXPECT_NEAR(incomplete_gamma(1, x), 1 - std::exp(-x), 1e-13) << x;
    EXPECT_NEAR(incomplete_gamma(0.5, x), std::erf(std::sqrt(x)), 1e-13) << x;
    // P(2, x) = 1 - (1 + x) e^-x.
    EXPECT_NEAR(incomplete_gamma(2, x), 1 - (1 + x) * std::exp(-x), 1e-13) << x;
  }
  EXPECT_DOUBLE_EQ(incomplete_gamma(3, 0), 0.0);
  // Large a: P(a, a) -> 1/2 (the median of Gamma(a) is just below a).
  EXPECT_NEAR(incomplete_gamma(1000, 1000), 0.5, 0.01);
  EXPECT_GT(incomplete_gamma(1000, 1000), 0.5);
  EXPECT_THROW(incomplete_gamma(0, 1), Error);
}

TEST(ChiSquare, TableQuantiles) {
  // 1.6103 is the 0.1 quantile of chi2(5); the 0.2 quantile is 2.3425 (the closed-form odd-dof
  // cdf 2 Phi(sqrt x) - 1 - sqrt(2 x / pi) e^(-x/2) (1 + x/3) confirms both).
  EXPECT_NEAR(chi2_quantile(0.1, 5), 1.6103, 1e-4);
  EXPECT_NEAR(chi2_quantile(0.2, 5), 2.342534, 1e-6);
  EXPECT_NEAR(chi2_quantile(0.95, 10), 18.307, 1e-3);
  EXPECT_NEAR(chi2_quantile(0.95, 1), 3.841459, 1e-6);
  EXPECT_NEAR(chi2_quantile(0.025, 5), 0.831212, 1e-6);
  // Two dof: the exponential with mean 2, x_q = -2 log(1 - q).
  EXPECT_NEAR(chi2_quantile(0.2, 2), -2 * std::log(0.8), 1e-12);
  // Tiny quantiles keep their relative precision.
  EXPECT_NEAR(chi2_quantile(1e-6, 2), -2 * std::log1p(-1e-6), 1e-18);
  EXPECT_NEAR(incomplete_gamma(2.5, 0.5 * chi2_quantile(0.7, 5)), 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(chi2_quantile(0, 4), 0.0);
  EXPECT_THROW(chi2_quantile(0.5, 0), Error);
}

TEST(Holm, TextbookExample) {
  std::vector<double> adjusted = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adjusted.size(), 4u);
  // Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running max.
  EXPECT_NEAR(adjusted[0], 0.03, 1e-15);
  EXPECT_NEAR(adjusted[1], 0.06, 1e-15);
  EXPECT_NEAR(adjusted[2], 0.06, 1e-15);
  EXPECT_NEAR(adjusted[3], 0.02, 1e-15);
}

TEST(Holm, CappedAtOneAndNeverBelowRaw) {
  std::vector<double> raw = {0.5, 0.2, 0.9, 0.3};
  std::vector<double> adjusted = holm_adjust(raw);
  EXPECT_DOUBLE_EQ(adjusted[0], 1.0);  // 2 x 0.5 capped, after 4 x 0.2 = 0.8 and 3 x 0.3 = 0.9
  EXPECT_DOUBLE_EQ(adjusted[1], 0.8);
  EXPECT_DOUBLE_EQ(adjusted[2], 1.0);
  EXPECT_DOUBLE_EQ(adjusted[3], 0.9);
  for (size_t i = 0; i < raw.size(); ++i) EXPECT_GE(adjusted[i], raw[i]);
  EXPECT_DOUBLE_EQ(holm_adjust({0.04})[0], 0.04);
  EXPECT_TRUE(holm_adjust({}).empty());
  EXPECT_THROW(holm_adjust({0.1, 1.5}), Error);
}

TEST(PairedEffect, HandComputedOverSeeds) {
  // d_s = 0.25, 0.25, 0.5: mean 1/3, sd 1/sqrt(48), se 1/12, t = 4 with 2 dof.
  SeedOutcomes a = {{1, 1, 0, 1}, {0, 1, 1, 1}, {1, 1, 1, 1}};
  SeedOutcomes b = {{0, 1, 0, 1}, {0, 0, 1, 1}, {1, 0, 1, 0}};
  Effect effect = paired_effect(a, b);
  EXPECT_NEAR(effect.estimate, 1.0 / 3, 1e-12);
  EXPECT_NEAR(effect.se, 1.0 / 12, 1e-12);
  EXPECT_DOUBLE_EQ(effect.dof, 2);
  EXPECT_NEAR(effect.p_value, 2 * (0.5 - 4 / (2 * std::sqrt(18.0))), 1e-10);
  EXPECT_NEAR(effect.ci.lower, 1.0 / 3 - 4.302653 / 12, 1e-6);
  EXPECT_NEAR(effect.ci.upper, 1.0 / 3 + 4.302653 / 12, 1e-6);
  EXPECT_EQ(effect.seeds, 3);
  EXPECT_EQ(effect.episodes, 4);
  EXPECT_EQ(effect.unit, "seeds");
  // The reverse comparison mirrors it.
  Effect reverse = paired_effect(b, a);
  EXPECT_NEAR(reverse.estimate, -1.0 / 3, 1e-12);
  EXPECT_NEAR(reverse.p_value, effect.p_value, 1e-12);
  // Extra seeds on one arm and extra episodes on the other do not pair: the same effect.
  SeedOutcomes a_long = a, b_long = b;
  a_long.push_back({0, 0, 0, 0});
  for (auto& row : b_long) row.push_back(1);
  Effect prefix = paired_effect(a_long, b_long);
  EXPECT_EQ(prefix.seeds, 3);
  EXPECT_EQ(prefix.episodes, 4);
  EXPECT_NEAR(prefix.estimate, effect.estimate, 1e-15);
  EXPECT_NEAR(prefix.p_value, effect.p_value, 1e-15);
}

TEST(PairedEffect, OneSeedRunsOverEpisodes) {
  // Differences 1, 0, 0, 1, 0: mean 0.4, sd sqrt(0.3), 4 dof.
  Effect effect = paired_effect({{1, 1, 0, 1, 1}}, {{0, 1, 0, 0, 1}});
  EXPECT_EQ(effect.unit, "episodes");
  EXPECT_EQ(effect.seeds, 1);
  EXPECT_EQ(effect.episodes, 5);
  EXPECT_DOUBLE_EQ(effect.dof, 4);
  EXPECT_NEAR(effect.estimate, 0.4, 1e-12);
  EXPECT_NEAR(effect.se, std::sqrt(0.3 / 5), 1e-12);
  double t = 0.4 / std::sqrt(0.3 / 5);
  EXPECT_NEAR(effect.p_value, 2 * student_t_cdf(-t, 4), 1e-12);
  EXPECT_NEAR(effect.ci.upper - effect.ci.lower, 2 * student_t_quantile(0.975, 4) * effect.se, 1e-9);
}

TEST(PairedEffect, IdenticalArmsAreNoEffect) {
  std::mt19937_64 rng(11);
  SeedOutcomes a = simulate_arm(rng, 5, 40, 0.5, 0.1);
  Effect effect = paired_effect(a, a);
  EXPECT_EQ(effect.estimate, 0.0);
  EXPECT_EQ(effect.se, 0.0);
  EXPECT_EQ(effect.p_value, 1.0);
  EXPECT_LE(effect.ci.lower, 0.0);
  EXPECT_GE(effect.ci.upper, 0.0);
  // One seed as well.
  Effect one = paired_effect({a[0]}, {a[0]});
  EXPECT_EQ(one.unit, "episodes");
  EXPECT_EQ(one.p_value, 1.0);
  EXPECT_EQ(one.estimate, 0.0);
}

TEST(PairedEffect, ConstantNonzeroDifferenceIsUntestable) {
  // Every seed differs by exactly 0.5: no spread to test against, so not certain either: p 1 and
  // the whole range (two seeds of a couple of 0/1 episodes agree by chance often).
  Effect effect = paired_effect({{1, 1}, {1, 0}, {1, 1}}, {{0, 1}, {0, 0}, {1, 0}});
  EXPECT_DOUBLE_EQ(effect.estimate, 0.5);
  EXPECT_EQ(effect.p_value, 1.0);
  EXPECT_DOUBLE_EQ(effect.ci.lower, -1.0);
  EXPECT_DOUBLE_EQ(effect.ci.upper, 1.0);
}

TEST(PairedEffect, ThrowsWhenNothingPairs) {
  EXPECT_THROW(paired_effect({}, {}), Error);
  EXPECT_THROW(paired_effect({{1, 0}}, {}), Error);
  EXPECT_THROW(paired_effect({{}, {}}, {{1}, {0}}), Error);  // no common episode
  EXPECT_THROW(paired_effect({{1, 0}}, {{0, 1}}, 0.0), Error);
  // Two seeds of one episode each do pair.
  EXPECT_NO_THROW(paired_effect({{1}, {0}}, {{0}, {0}}));
}

TEST(PairedEffect, SinglePairIsTheWholeRange) {
  // One seed, one episode: no spread to test against, so the interval is [-1, 1] and p 1.
  Effect effect = paired_effect({{1, 1}}, {{0}});
  EXPECT_EQ(effect.seeds, 1);
  EXPECT_EQ(effect.episodes, 1);
  EXPECT_EQ(effect.unit, "episodes");
  EXPECT_DOUBLE_EQ(effect.estimate, 1.0);
  EXPECT_DOUBLE_EQ(effect.ci.lower, -1.0);
  EXPECT_DOUBLE_EQ(effect.ci.upper, 1.0);
  EXPECT_DOUBLE_EQ(effect.p_value, 1.0);
}

// The sd of d_s implied by the simulated design: Var(pA) + Var(pB) between seeds, plus the
// episode part E[|pA - pB| - (pA - pB)^2] / E (with common random numbers a - b is +-1 with
// probability |pA - pB|), the expectation by an independent Monte Carlo.
double implied_sigma_d(double mean_a, double mean_b, double sd, int episodes) {
  std::mt19937_64 rng(987654321);
  const int draws = 2000000;
  double sum = 0;
  for (int i = 0; i < draws; ++i) {
    double delta = beta_draw(rng, mean_a, sd) - beta_draw(rng, mean_b, sd);
    sum += std::fabs(delta) - delta * delta;
  }
  return std::sqrt(2 * sd * sd + sum / draws / episodes);
}

TEST(PairedEffect, CoverageAndWidthBySimulation) {
  const int studies = 1000, seeds = 8, episodes = 100;
  const double mean_a = 0.45, mean_b = 0.35, sd = 0.08, truth = 0.10;
  std::mt19937_64 rng(20240601);
  int covered = 0;
  double width = 0;
  for (int i = 0; i < studies; ++i) {
    TwoArms arms = simulate_arms(rng, seeds, episodes, mean_a, mean_b, sd);
    Effect effect = paired_effect(arms.a, arms.b);
    ASSERT_EQ(effect.unit, "seeds");
    covered += effect.ci.lower <= truth && truth <= effect.ci.upper;
    width += effect.ci.upper - effect.ci.lower;
  }
  double coverage = double(covered) / studies;
  double implied = 2 * student_t_quantile(0.975, seeds - 1) * implied_sigma_d(mean_a, mean_b, sd, episodes) /
                   std::sqrt(double(seeds));
  double ratio = width / studies / implied;
  std::printf("coverage %.3f, mean width %.4f, implied %.4f, ratio %.3f\n", coverage, width / studies, implied, ratio);
  EXPECT_GE(coverage, 0.93);
  EXPECT_NEAR(ratio, 1.0, 0.10);
}

TEST(PairedEffect, NullFalsePositiveRateBySimulation) {
  const int studies = 1000;
  std::mt19937_64 rng(777);
  int over_seeds = 0, over_episodes = 0;
  for (int i = 0; i < studies; ++i) {
    // Eight seeds per arm, equal mean rates, paired episodes.
    TwoArms arms = simulate_arms(rng, 8, 100, 0.4, 0.4, 0.08);
    over_seeds += paired_effect(arms.a, arms.b).p_value < 0.05;
    // One seed per arm at the same rate, independent episodes: the episode-unit t.
    TwoArms one = simulate_arms(rng, 1, 100, 0.4, 0.4, 1e-6, false);
    Effect effect = paired_effect(one.a, one.b);
    ASSERT_EQ(effect.unit, "episodes");
    over_episodes += effect.p_value < 0.05;
  }
  double rate_seeds = double(over_seeds) / studies, rate_episodes = double(over_episodes) / studies;
  std::printf("false-positive rate: seeds %.3f, one seed %.3f\n", rate_seeds, rate_episodes);
  EXPECT_LE(rate_seeds, 0.07);
  EXPECT_LE(rate_episodes, 0.07);
  // Not a test that never rejects.
  EXPECT_GE(rate_seeds, 0.03);
  EXPECT_GE(rate_episodes, 0.03);
}

TEST(VarianceComponents, HandComputed) {
  // Rates 1, 0.25, 0.75; within variances 0, 1/4, 1/4 (unbiased over 4 episodes).
  Components c = variance_components({{1, 1, 1, 1}, {0, 0, 0, 1}, {1, 1, 0, 1}});
  EXPECT_EQ(c.seeds, 3);
  EXPECT_EQ(c.episodes, 4);
  EXPECT_NEAR(c.mean, 2.0 / 3, 1e-12);
  EXPECT_NEAR(c.sigma_episode, std::sqrt(1.0 / 6), 1e-12);
  double between = 42.0 / 288;  // sample variance of the rates
  EXPECT_NEAR(c.sigma_seed, std::sqrt(between - 1.0 / 24), 1e-12);
  // Upper 80 %: chi2(2) lower 0.2 quantile is -2 log 0.8.
  EXPECT_NEAR(c.sigma_seed_upper, std::sqrt(between * 2 / (-2 * std::log(0.8)) - 1.0 / 24), 1e-9);
  // Rows of unequal length use the shortest prefix.
  Components prefix = variance_components({{1, 1, 1, 1, 0}, {0, 0, 0, 1}, {1, 1, 0, 1, 1, 1}});
  EXPECT_EQ(prefix.episodes, 4);
  EXPECT_NEAR(prefix.sigma_seed, c.sigma_seed, 1e-15);
  // One seed: no seed variance to estimate or bound.
  Components one = variance_components({{1, 0, 1, 1}});
  EXPECT_EQ(one.sigma_seed, 0.0);
  EXPECT_EQ(one.sigma_seed_upper, 0.0);
  EXPECT_NEAR(one.sigma_episode, 0.5, 1e-12);
  EXPECT_THROW(variance_components({}), Error);
  // One episode per seed: nothing separates the parts, the seed sd holds the episode noise.
  Components single = variance_components({{1}, {0}, {1}, {1}});
  EXPECT_EQ(single.episodes, 1);
  EXPECT_EQ(single.sigma_episode, 0.0);
  EXPECT_NEAR(single.sigma_seed, std::sqrt(0.25), 1e-12);  // sample sd of 1, 0, 1, 1
  EXPECT_GT(single.sigma_seed_upper, single.sigma_seed);
}

TEST(VarianceComponents, RecoversSimulatedComponents) {
  // Seed rates Beta(mean 0.5, sd 0.1): sigma_seed 0.1, sigma_episode^2 = E p(1 - p) = 0.25 - 0.01.
  std::mt19937_64 rng(4242);
  Components c = variance_components(simulate_arm(rng, 2000, 200, 0.5, 0.1));
  EXPECT_NEAR(c.sigma_seed / 0.1, 1.0, 0.05);
  EXPECT_NEAR(c.sigma_episode / std::sqrt(0.24), 1.0, 0.01);
  EXPECT_NEAR(c.mean, 0.5, 0.01);
  EXPECT_GE(c.sigma_seed_upper, c.sigma_seed);
  // Without the episode part subtracted the seed sd would read sqrt(0.01 + 0.24 / 200).
  EXPECT_LT(c.sigma_seed, 0.5 * (0.1 + std::sqrt(0.01 + 0.24 / 200)));
}

TEST(VarianceComponents, FewSeedsUpperBoundExceedsAndCovers) {
  // Six seeds: the 80 % upper bound lies above the point estimate and above the true
  // sigma_seed in about 80 % of designs.
  std::mt19937_64 rng(99);
  const int designs = 1000;
  int above_truth = 0;
  for (int i = 0; i < designs; ++i) {
    Components c = variance_components(simulate_arm(rng, 6, 200, 0.5, 0.1), 0.8);
    ASSERT_GT(c.sigma_seed_upper, c.sigma_seed);
    above_truth += c.sigma_seed_upper >= 0.1;
  }
  double rate = double(above_truth) / designs;
  std::printf("sigma_seed_upper >= truth in %.3f of designs\n", rate);
  EXPECT_NEAR(rate, 0.8, 0.05);
}

TEST(VarianceComponents, PairComponentsOfCommonRandomNumbers) {
  const double mean_a = 0.45, mean_b = 0.35, sd = 0.08;
  std::mt19937_64 rng(5150);
  TwoArms arms = simulate_arms(rng, 2000, 200, mean_a, mean_b, sd);
  PairComponents pc = pair_components(arms.a, arms.b);
  EXPECT_NEAR(pc.a.sigma_seed / sd, 1.0, 0.05);
  EXPECT_NEAR(pc.b.sigma_seed / sd, 1.0, 0.05);
  // Independent seed rates: the difference's seed sd is sqrt(2) sd.
  EXPECT_NEAR(pc.sigma_d_seed / (std::sqrt(2.0) * sd), 1.0, 0.05);
  EXPECT_GE(pc.sigma_d_seed_upper, pc.sigma_d_seed);
  // Within a seed pair cov(y_a, y_b) = min(pA, pB) - pA pB; Monte Carlo over the rates.
  std::mt19937_64 mc(31337);
  double cov = 0, var_a = 0, var_b = 0, var_d = 0;
  const int draws = 1000000;
  for (int i = 0; i < draws; ++i) {
    double pa = beta_draw(mc, mean_a, sd), pb = beta_draw(mc, mean_b, sd);
    cov += std::min(pa, pb) - pa * pb;
    var_a += pa * (1 - pa);
    var_b += pb * (1 - pb);
    var_d += std::fabs(pa - pb) - (pa - pb) * (pa - pb);
  }
  EXPECT_NEAR(pc.episode_correlation, cov / std::sqrt(var_a * var_b), 0.01);
  EXPECT_NEAR(pc.sigma_d_episode, std::sqrt(var_d / draws), 0.01);
  // Pooled moments: var(a - b) = var a + var b - 2 rho sd_a sd_b exactly.
  double sa = pc.a.sigma_episode, sb = pc.b.sigma_episode;
  EXPECT_NEAR(pc.sigma_d_episode * pc.sigma_d_episode, sa * sa + sb * sb - 2 * pc.episode_correlation * sa * sb,
              1e-12);
  // Identical arms: correlation 1, no difference at all.
  PairComponents same = pair_components(arms.a, arms.a);
  EXPECT_NEAR(same.episode_correlation, 1.0, 1e-12);
  EXPECT_EQ(same.sigma_d_episode, 0.0);
  EXPECT_EQ(same.sigma_d_seed, 0.0);
  // A constant arm has no correlation to report.
  SeedOutcomes constant(arms.a.size(), std::vector<double>(arms.a[0].size(), 1.0));
  EXPECT_EQ(pair_components(arms.a, constant).episode_correlation, 0.0);
}

TEST(MinimumDetectableEffect, ClosedFormAndConsistency) {
  // Ten seeds: (t_{0.975, 9} + t_{0.8, 9}) sd / sqrt(10), table quantiles.
  double sd = std::sqrt(0.05 * 0.05 + 0.5 * 0.5 / 100);
  EXPECT_NEAR(minimum_detectable_effect(0.05, 0.5, 10, 100), (2.262157 + 0.883029) * sd / std::sqrt(10.0), 1e-5);
  EXPECT_TRUE(std::isinf(minimum_detectable_effect(0.05, 0.5, 1, 100)));
  EXPECT_TRUE(std::isinf(minimum_detectable_effect(0.05, 0.5, 0, 100)));
  // More episodes shrink only the episode part.
  EXPECT_LT(minimum_detectable_effect(0.05, 0.5, 10, 400), minimum_detectable_effect(0.05, 0.5, 10, 100));
  EXPECT_GT(minimum_detectable_effect(0.05, 0.5, 10, 400), minimum_detectable_effect(0.05, 0.0, 10, 400));
  for (double effect : {0.02, 0.05, 0.1, 0.3}) {
    int s = seeds_needed(0.05, 0.5, 100, effect);
    ASSERT_GE(s, 2) << effect;
    EXPECT_LE(minimum_detectable_effect(0.05, 0.5, s, 100), effect);
    if (s > 2) {
      EXPECT_GT(minimum_detectable_effect(0.05, 0.5, s - 1, 100), effect);
    }
  }
  // A large effect needs the minimum, an unreachable one none.
  EXPECT_EQ(seeds_needed(0.05, 0.5, 100, 10.0), 2);
  EXPECT_EQ(seeds_needed(0.05, 0.5, 100, 0.001, 0.05, 0.8, 50), 0);
  EXPECT_EQ(seeds_needed(0.05, 0.5, 100, 0.05, 0.05, 0.8, 1), 0);
}

TEST(MinimumDetectableEffect, PowerBySimulation) {
  const double sigma_seed = 0.05, sigma_episode = 0.5, effect = 0.05;
  const int episodes = 100;
  int seeds = seeds_needed(sigma_seed, sigma_episode, episodes, effect);
  ASSERT_GE(seeds, 2);
  // d_s ~ Normal(effect, sd) with the sd the design implies; one value per seed.
  double sd = std::sqrt(sigma_seed * sigma_seed + sigma_episode * sigma_episode / episodes);
  std::mt19937_64 rng(123);
  std::normal_distribution<double> d(effect, sd);
  const int studies = 1000;
  int rejected = 0;
  for (int i = 0; i < studies; ++i) {
    SeedOutcomes a(seeds), b(seeds, std::vector<double>{0.0});
    for (auto& row : a) row = {d(rng)};
    rejected += paired_effect(a, b).p_value < 0.05;
  }
  double power = double(rejected) / studies;
  std::printf("seeds needed %d, simulated power %.3f\n", seeds, power);
  EXPECT_GE(power, 0.72);
  EXPECT_LE(power, 0.90);
}

}  // namespace
}  // namespace egowam::eval
