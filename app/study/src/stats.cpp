#include "cubedagger/study/stats.hpp"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>
#include <numeric>

#include "cubedagger/random.hpp"

namespace cubedagger::study {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

double normal_sf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

double normal_upper_quantile(double q) {
  return boost::math::quantile(boost::math::complement(boost::math::normal(), q));
}

double wilcoxon_signed_rank_p(const std::vector<double>& d_in, int alternative) {
  std::vector<double> d;
  for (double x : d_in) {
    if (std::isfinite(x) && x != 0.0) d.push_back(x);
  }
  const int n = static_cast<int>(d.size());
  if (n == 0) return 1.0;
  // Average ranks of |d|.
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int i, int j) {
    return std::abs(d[std::size_t(i)]) < std::abs(d[std::size_t(j)]);
  });
  std::vector<double> rank(static_cast<std::size_t>(n));
  bool ties = false;
  double tie_term = 0;  // sum (t^3 - t)
  for (int i = 0; i < n;) {
    int j = i;
    while (j + 1 < n && std::abs(d[std::size_t(order[std::size_t(j + 1)])]) ==
                            std::abs(d[std::size_t(order[std::size_t(i)])]))
      ++j;
    const double r = 0.5 * (i + j) + 1.0;
    for (int k = i; k <= j; ++k) rank[std::size_t(order[std::size_t(k)])] = r;
    const double t = j - i + 1;
    if (t > 1) {
      ties = true;
      tie_term += t * t * t - t;
    }
    i = j + 1;
  }
  double w_plus = 0;
  for (int i = 0; i < n; ++i) {
    if (d[std::size_t(i)] > 0) w_plus += rank[std::size_t(i)];
  }
  const double total = 0.5 * n * (n + 1);
  if (!ties && n <= 60) {
    // Exact: number of subsets of {1..n} with each rank sum.
    const int max_sum = n * (n + 1) / 2;
    std::vector<double> count(std::size_t(max_sum) + 1, 0.0);
    count[0] = 1.0;
    for (int r = 1; r <= n; ++r) {
      for (int s = max_sum; s >= r; --s) count[std::size_t(s)] += count[std::size_t(s - r)];
    }
    const double all = std::ldexp(1.0, n);
    const int w = static_cast<int>(std::lround(w_plus));
    double upper = 0, lower = 0;  // P(W+ >= w), P(W+ <= w)
    for (int s = 0; s <= max_sum; ++s) {
      if (s >= w) upper += count[std::size_t(s)];
      if (s <= w) lower += count[std::size_t(s)];
    }
    upper /= all;
    lower /= all;
    if (alternative > 0) return upper;
    if (alternative < 0) return lower;
    return std::min(1.0, 2.0 * std::min(upper, lower));
  }
  const double mean = 0.5 * total;
  const double var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - tie_term / 48.0;
  if (!(var > 0)) return 1.0;
  const double sd = std::sqrt(var);
  const double upper = normal_sf((w_plus - mean - 0.5) / sd);
  const double lower = normal_sf((mean - w_plus - 0.5) / sd);
  if (alternative > 0) return std::min(1.0, upper);
  if (alternative < 0) return std::min(1.0, lower);
  return std::min(1.0, 2.0 * std::min(upper, lower));
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
  std::vector<double> adjusted(p.size());
  const double m = static_cast<double>(p.size());
  double running = 0;
  for (std::size_t r = 0; r < order.size(); ++r) {
    running = std::max(running, std::min(1.0, (m - double(r)) * p[order[r]]));
    adjusted[order[r]] = running;
  }
  return adjusted;
}

void bootstrap_mean_ci(const std::vector<double>& d, double level, int resamples,
                       std::uint64_t seed, double& lo, double& hi) {
  lo = hi = kNaN;
  if (d.empty() || resamples < 1) return;
  Rng rng(seed);
  std::vector<double> means(static_cast<std::size_t>(resamples));
  const auto n = static_cast<std::uint64_t>(d.size());
  for (auto& m : means) {
    double s = 0;
    for (std::uint64_t i = 0; i < n; ++i) s += d[std::size_t(rng.below(n))];
    m = s / double(n);
  }
  std::sort(means.begin(), means.end());
  const double tail = 0.5 * (1.0 - level);
  auto at = [&](double q) {
    const double pos = q * double(resamples - 1);
    const auto i = static_cast<std::size_t>(std::floor(pos));
    const double f = pos - double(i);
    return i + 1 < means.size() ? means[i] * (1 - f) + means[i + 1] * f : means[i];
  };
  lo = at(tail);
  hi = at(1.0 - tail);
}

}  // namespace cubedagger::study
