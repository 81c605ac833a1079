#pragma once
// The statistics of the study's tables: the Wilcoxon signed-rank test on paired differences,
// Holm's step-down adjustment, the percentile bootstrap interval of a mean, and the standard
// normal's upper tail and its quantile (Boost.Math).

#include <cstdint>
#include <vector>

namespace cubedagger::study {

/// Two-sided (alternative 0), greater (+1: median > 0) or less (-1) p-value of the Wilcoxon
/// signed-rank test on paired differences. Zero differences are dropped (Wilcoxon's method);
/// exact null distribution when no |d| ties remain and n <= 60, else the normal approximation
/// with tie and continuity corrections. 1 when no non-zero difference remains.
double wilcoxon_signed_rank_p(const std::vector<double>& d, int alternative = 0);

/// Holm's step-down adjustment of the p-values of one family (same order as `p`).
std::vector<double> holm_adjust(const std::vector<double>& p);

/// Percentile bootstrap interval of the mean of `d` (deterministic for a given seed).
void bootstrap_mean_ci(const std::vector<double>& d, double level, int resamples,
                       std::uint64_t seed, double& lo, double& hi);

/// P(Z > z) for a standard normal Z.
double normal_sf(double z);
/// z with P(Z > z) = q, 0 < q < 1 (Boost.Math's normal quantile of the complement).
double normal_upper_quantile(double q);

}  // namespace cubedagger::study
