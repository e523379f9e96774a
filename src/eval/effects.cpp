#include "egowam/eval/effects.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "egowam/core/error.h"

namespace egowam::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Solves f(x) = target for an increasing f on [lo, hi]; the tolerance is relative so tiny
// chi-square quantiles keep their digits.
template <typename F>
double bisect_increasing(F f, double target, double lo, double hi) {
  for (int i = 0; i < 400 && hi - lo > 1e-15 * hi; ++i) {
    double mid = 0.5 * (lo + hi);
    if (f(mid) < target) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

void check_level(double level, const char* name) {
  check(level > 0 && level < 1, name, " needs a level in (0, 1), got ", level);
}

// The common prefix of some arms: the first `seeds` rows and the first `episodes` entries.
struct Prefix {
  int seeds = 0, episodes = 0;
};

Prefix common_prefix(const SeedOutcomes& a, const SeedOutcomes* b) {
  Prefix out;
  size_t seeds = b ? std::min(a.size(), b->size()) : a.size();
  if (seeds == 0) return out;
  size_t episodes = std::numeric_limits<size_t>::max();
  for (size_t s = 0; s < seeds; ++s) {
    episodes = std::min(episodes, a[s].size());
    if (b) episodes = std::min(episodes, (*b)[s].size());
  }
  out.seeds = int(seeds);
  out.episodes = int(episodes);
  return out;
}

double mean_of(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size()); }

// Unbiased sample variance (n - 1 in the denominator); needs two values.
double sample_variance(const std::vector<double>& v) {
  double m = mean_of(v), ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return ss / double(v.size() - 1);
}

// Paired t over the values d (estimate = their mean), the shared tail of both units.
Effect t_effect(const std::vector<double>& d, double alpha) {
  Effect out;
  double n = double(d.size());
  out.estimate = mean_of(d);
  out.dof = n - 1;
  out.se = std::sqrt(sample_variance(d) / n);
  if (out.se == 0) {
    // Every difference equal: no spread to test against. Nothing differs (identical arms) is no
    // effect; a constant nonzero difference (a few seeds of a few 0/1 episodes) is untestable,
    // not certain: the whole range and p 1.
    out.p_value = 1.0;
    out.ci = out.estimate == 0 ? Interval{0.0, 0.0} : Interval{-1.0, 1.0};
    return out;
  }
  double t = out.estimate / out.se;
  // The lower tail at -|t| keeps small p-values accurate (1 - cdf would cancel).
  out.p_value = std::min(1.0, 2.0 * student_t_cdf(-std::fabs(t), out.dof));
  double half = student_t_quantile(1 - alpha / 2, out.dof) * out.se;
  out.ci = {out.estimate - half, out.estimate + half};
  return out;
}

// Moment decomposition of the first `episodes` entries of each row (see the header).
Components components_of(const SeedOutcomes& y, Prefix prefix, double confidence) {
  check(prefix.seeds > 0 && prefix.episodes > 0, "variance components need at least one seed and episode, got ",
        prefix.seeds, " seeds and ", prefix.episodes, " episodes");
  check_level(confidence, "variance_components");
  Components out;
  out.seeds = prefix.seeds;
  out.episodes = prefix.episodes;
  const double E = prefix.episodes;
  std::vector<double> rates(prefix.seeds);
  double within = 0;
  for (int s = 0; s < prefix.seeds; ++s) {
    std::vector<double> row(y[s].begin(), y[s].begin() + prefix.episodes);
    rates[s] = mean_of(row);
    if (prefix.episodes > 1) within += sample_variance(row);  // one episode: nothing to separate
  }
  within /= prefix.seeds;
  out.mean = mean_of(rates);  // rows of equal length: the mean of every outcome in the prefix
  out.sigma_episode = std::sqrt(within);
  if (prefix.seeds < 2) return out;
  const double dof = prefix.seeds - 1;
  double between = sample_variance(rates);
  out.sigma_seed = std::sqrt(std::max(0.0, between - within / E));
  // (S - 1) var / sigma^2 ~ chi2(S - 1): its lower quantile bounds the variance from above.
  double between_upper = between * dof / chi2_quantile(1 - confidence, dof);
  out.sigma_seed_upper = std::sqrt(std::max(0.0, between_upper - within / E));
  return out;
}

}  // namespace

double student_t_cdf(double t, double dof) {
  check(dof > 0, "student_t_cdf needs dof > 0, got ", dof);
  check(!std::isnan(t), "student_t_cdf needs a number, got NaN");
  double tail = std::isinf(t) ? 0.0 : 0.5 * incomplete_beta(dof / (dof + t * t), 0.5 * dof, 0.5);
  return t >= 0 ? 1.0 - tail : tail;
}

double incomplete_gamma(double a, double x) {
  check(a > 0 && x >= 0, "incomplete_gamma needs a > 0 and x >= 0, got a = ", a, ", x = ", x);
  if (x == 0) return 0.0;
  if (std::isinf(x)) return 1.0;
  double log_front = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    // Series P = front / a * sum x^n / ((a + 1) ... (a + n)): converges fast below a + 1.
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 100000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * 1e-16) break;
    }
    return std::min(1.0, std::exp(log_front) * sum);
  }
  // Continued fraction for Q = 1 - P (modified Lentz), converging above a + 1.
  const double kTiny = 1e-300;
  double b = x + 1 - a, c = 1 / kTiny, d = 1 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1 / d;
    double step = d * c;
    h *= step;
    if (std::fabs(step - 1) < 1e-16) break;
  }
  return std::max(0.0, 1.0 - std::exp(log_front) * h);
}

double chi2_quantile(double q, double dof) {
  check(dof > 0, "chi2_quantile needs dof > 0, got ", dof);
  check(q >= 0 && q <= 1, "chi2_quantile needs q in [0, 1], got ", q);
  if (q == 0) return 0.0;
  if (q == 1) return kInf;
  auto cdf = [&](double x) { return incomplete_gamma(0.5 * dof, 0.5 * x); };
  double hi = std::max(1.0, dof);
  while (cdf(hi) < q && hi < 1e300) hi *= 2;
  return bisect_increasing(cdf, q, 0.0, hi);
}

Effect paired_effect(const SeedOutcomes& a, const SeedOutcomes& b, double alpha) {
  check_level(alpha, "paired_effect");
  Prefix prefix = common_prefix(a, &b);
  check(prefix.seeds > 0 && prefix.episodes > 0, "paired_effect: nothing pairs (", a.size(), " and ", b.size(),
        " seeds, ", prefix.episodes, " common episodes)");
  Effect out;
  if (prefix.seeds == 1) {
    if (prefix.episodes == 1) {  // one pair tells nothing about its spread: the whole range, p 1
      out.estimate = a[0][0] - b[0][0];
      out.ci = {-1.0, 1.0};
      out.se = std::numeric_limits<double>::quiet_NaN();
      out.unit = "episodes";
      out.seeds = out.episodes = 1;
      return out;
    }
    std::vector<double> d(prefix.episodes);
    for (int e = 0; e < prefix.episodes; ++e) d[e] = a[0][e] - b[0][e];
    out = t_effect(d, alpha);
    out.unit = "episodes";
  } else {
    std::vector<double> d(prefix.seeds, 0.0);
    for (int s = 0; s < prefix.seeds; ++s) {
      for (int e = 0; e < prefix.episodes; ++e) d[s] += a[s][e] - b[s][e];
      d[s] /= prefix.episodes;
    }
    out = t_effect(d, alpha);
    out.unit = "seeds";
  }
  out.seeds = prefix.seeds;
  out.episodes = prefix.episodes;
  return out;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  for (double v : p) check(v >= 0 && v <= 1, "holm_adjust needs p-values in [0, 1], got ", v);
  const size_t m = p.size();
  std::vector<size_t> order(m);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  std::vector<double> out(m);
  // The running max keeps the adjusted values in the order of the raw ones (step-down).
  double running = 0;
  for (size_t k = 0; k < m; ++k) {
    running = std::max(running, std::min(1.0, double(m - k) * p[order[k]]));
    out[order[k]] = running;
  }
  return out;
}

Components variance_components(const SeedOutcomes& y, double confidence) {
  return components_of(y, common_prefix(y, nullptr), confidence);
}

PairComponents pair_components(const SeedOutcomes& a, const SeedOutcomes& b, double confidence) {
  Prefix prefix = common_prefix(a, &b);
  PairComponents out;
  out.a = components_of(a, prefix, confidence);
  out.b = components_of(b, prefix, confidence);
  SeedOutcomes diff(prefix.seeds, std::vector<double>(prefix.episodes));
  double cov = 0, var_a = 0, var_b = 0;
  for (int s = 0; s < prefix.seeds; ++s) {
    double mean_a = 0, mean_b = 0;
    for (int e = 0; e < prefix.episodes; ++e) {
      mean_a += a[s][e];
      mean_b += b[s][e];
      diff[s][e] = a[s][e] - b[s][e];
    }
    mean_a /= prefix.episodes;
    mean_b /= prefix.episodes;
    for (int e = 0; e < prefix.episodes; ++e) {
      double da = a[s][e] - mean_a, db = b[s][e] - mean_b;
      cov += da * db;
      var_a += da * da;
      var_b += db * db;
    }
  }
  // The common denominator S (E - 1) cancels in the ratio.
  out.episode_correlation = var_a > 0 && var_b > 0 ? cov / std::sqrt(var_a * var_b) : 0.0;
  Components d = components_of(diff, prefix, confidence);
  out.sigma_d_episode = d.sigma_episode;
  out.sigma_d_seed = d.sigma_seed;
  out.sigma_d_seed_upper = d.sigma_seed_upper;
  return out;
}

double minimum_detectable_effect(double sigma_d_seed, double sigma_d_episode, int seeds, int episodes, double alpha,
                                 double power) {
  check(sigma_d_seed >= 0 && sigma_d_episode >= 0, "minimum_detectable_effect needs sds >= 0, got ", sigma_d_seed,
        " and ", sigma_d_episode);
  check(episodes > 0, "minimum_detectable_effect needs episodes > 0, got ", episodes);
  check_level(alpha, "minimum_detectable_effect (alpha)");
  check_level(power, "minimum_detectable_effect (power)");
  if (seeds < 2) return kInf;
  const double dof = seeds - 1;
  double sd = std::sqrt(sigma_d_seed * sigma_d_seed + sigma_d_episode * sigma_d_episode / episodes);
  double multiplier = student_t_quantile(1 - alpha / 2, dof) + student_t_quantile(power, dof);
  return multiplier * sd / std::sqrt(double(seeds));
}

int seeds_needed(double sigma_d_seed, double sigma_d_episode, int episodes, double effect, double alpha, double power,
                 int max_seeds) {
  // A two-sided test detects -effect as well as effect.
  const double target = std::fabs(effect);
  auto detects = [&](int s) {
    return minimum_detectable_effect(sigma_d_seed, sigma_d_episode, s, episodes, alpha, power) <= target;
  };
  if (max_seeds < 2 || !detects(max_seeds)) return 0;
  // The minimum detectable effect falls with S (both quantiles and 1 / sqrt(S) shrink): bisect.
  int lo = 1, hi = max_seeds;  // detects(hi); lo fails (or is below the range)
  while (hi - lo > 1) {
    int mid = lo + (hi - lo) / 2;
    if (detects(mid)) hi = mid; else lo = mid;
  }
  return hi;
}

}  // namespace egowam::eval
