#pragma once
// Comparing arms of a study with the training seed as the unit (issue 43). Every arm is trained
// on the same list of training seeds and every arm x seed is evaluated on the same list of
// episode seeds, so outcomes[s][e] of two arms pair by training seed s and by episode seed e.
//
// An effect of arm a over arm b is the mean over seeds of the per-seed paired difference
//   d_s = mean_e (a[s][e] - b[s][e]),
// with a Student-t interval and p-value over the S values d_s (a paired t over seeds; dof
// S - 1). Each training seed s is evaluated on its own block of episode seeds, the same block
// for every arm (the study's evaluations do this), so the d_s are independent and each carries
// both the seed-to-seed variance of the policies and its own finite episode sample: the
// interval covers both, and it is about the split, not about one fixed set of episodes.
// Pairing by episode seed removes the episode difficulty the two arms share. With one seed only the t runs over the E paired episode differences and
// the interval holds episode noise only (unit "episodes": not evidence about training seeds).
//
// Variance components by the method of moments: within a seed an outcome varies around the
// seed's rate with sigma_episode; the seed rates p_s vary with sigma_seed, so
//   Var_s(mean_e y[s][e]) = sigma_seed^2 + sigma_episode^2 / E.
// Few seeds pin sigma_seed poorly (six give about [0.6, 2.5] x sigma at 95 %), so a design is
// sized from a one-sided upper confidence bound: the chi-square bound on Var_s with S - 1 dof.
// Plain C++; no dependencies.
#include <string>
#include <vector>

#include "egowam/eval/bounds.h"

namespace egowam::eval {

/// outcomes[s][e]: one arm's result (success 0/1, or a score in [0, 1]) on episode seed e of
/// training seed s. Every row has the same episode seeds in the same order.
using SeedOutcomes = std::vector<std::vector<double>>;

struct Effect {
  double estimate = 0;  ///< mean paired difference a - b
  Interval ci;          ///< two-sided 1 - alpha (not clipped)
  double se = 0;        ///< standard error of the estimate
  double p_value = 1;   ///< two-sided, against no effect
  double dof = 0;
  int seeds = 0, episodes = 0;  ///< paired seeds and episodes used (the common prefix of both)
  /// "seeds": paired t over seeds; "episodes": one seed, paired t over episodes.
  std::string unit;
};

/// The paired effect of a over b (see above); pairs the first min(S_a, S_b) seeds and the first
/// min(E_a, E_b) episodes. A comparison of identical outcomes is estimate 0, p 1. Differences
/// without spread (every d_s equal but not 0) and a single pair (one seed, one episode) have
/// the interval [-1, 1] and p 1. Throws egowam::Error when nothing pairs.
Effect paired_effect(const SeedOutcomes& a, const SeedOutcomes& b, double alpha = 0.05);

/// Holm's step-down adjustment of p-values (family-wise error at the nominal level), in the
/// input order; each adjusted value in [p, 1].
std::vector<double> holm_adjust(const std::vector<double>& p);

/// P(T <= t) for Student's t with `dof` degrees of freedom.
double student_t_cdf(double t, double dof);
/// Regularised lower incomplete gamma P(a, x).
double incomplete_gamma(double a, double x);
/// The q quantile of the chi-square distribution with `dof` degrees of freedom.
double chi2_quantile(double q, double dof);

/// One arm's variance components (see above). With one episode per seed the episode part
/// cannot be separated: sigma_episode is 0 and sigma_seed holds the episode noise too.
struct Components {
  int seeds = 0, episodes = 0;  ///< S and E (E: the shortest row)
  double mean = 0;              ///< over every outcome
  double sigma_episode = 0;     ///< within-seed sd of one outcome, pooled over seeds
  double sigma_seed = 0;        ///< sd of the seed rates (episode part removed; >= 0)
  /// One-sided upper `confidence` bound on sigma_seed (0 for one seed: nothing to bound).
  double sigma_seed_upper = 0;
};
Components variance_components(const SeedOutcomes& y, double confidence = 0.8);

/// The components of a paired comparison: each arm's, the within-seed correlation of the two
/// arms' outcomes on the same episode seed (pooled over seeds; 0 where either is constant), and
/// the components of the paired difference itself, which size a design.
struct PairComponents {
  Components a, b;
  double episode_correlation = 0;
  double sigma_d_episode = 0;     ///< within-seed sd of one episode's difference a - b
  double sigma_d_seed = 0;        ///< seed-level sd of d_s with the episode part removed
  double sigma_d_seed_upper = 0;  ///< its one-sided upper `confidence` bound
};
PairComponents pair_components(const SeedOutcomes& a, const SeedOutcomes& b, double confidence = 0.8);

/// The smallest |effect| a paired t over `seeds` seeds with `episodes` episodes each detects at
/// two-sided level alpha with the given power, where d_s has sd
/// sqrt(sigma_d_seed^2 + sigma_d_episode^2 / episodes): (t_{1-alpha/2} + t_{power}) sd / sqrt(S),
/// dof S - 1. Infinite for fewer than 2 seeds.
double minimum_detectable_effect(double sigma_d_seed, double sigma_d_episode, int seeds, int episodes,
                                 double alpha = 0.05, double power = 0.8);

/// The fewest seeds (2 .. max_seeds) whose minimum detectable effect is <= effect; 0 if none.
int seeds_needed(double sigma_d_seed, double sigma_d_episode, int episodes, double effect, double alpha = 0.05,
                 double power = 0.8, int max_seeds = 1000);

}  // namespace egowam::eval
