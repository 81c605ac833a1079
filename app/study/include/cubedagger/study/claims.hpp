#pragma once
// The orderings the paper's text states about its simulation study (Sec. IV-A, "Results"), and
// their test on a study: per task and pooled over the tasks, the paired difference over seeds,
// its bootstrap 95 % interval, a Wilcoxon signed-rank p-value and a verdict.
//
// Decision rule (fixed before any study was looked at):
// - pairs: the same seed of the two conditions (same initial states, same policy seed); pooled
//   over tasks, each seed's value is its mean over the tasks, so n is the number of seeds;
// - a directional claim ("A > B") is tested two-sided; with Holm's correction over every row of
//   the report (all claims x all scopes, family-wise alpha 0.05) it is *reproduced* when its
//   adjusted p is below alpha and the mean difference has the claimed sign, *not reproduced* when
//   the adjusted p is below alpha with the opposite sign, else *inconclusive*;
// - an equivalence ("A ~ B") is tested by two one-sided signed-rank tests against the stated
//   margin (TOST, p = the larger of the two); *reproduced* when that p, Holm-adjusted in the
//   same family, is below alpha; *not reproduced* when the two-sided test, Bonferroni-corrected
//   over the family, is below alpha and the bootstrap interval lies entirely outside
//   [-margin, margin]; else *inconclusive*.
// Margins (normalised units, expert - zero action = 1; Diff in normalised action units):
// Retention 0.05, Robustness 0.10, Diff 0.01.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "cubedagger/study/stats.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {

enum class Relation { kGreater, kLess, kEquivalent };

struct Claim {
  std::string id;      ///< short name, e.g. "robustness C1 > EV2"
  std::string lines;   ///< lines of the paper's LaTeX source that state it
  std::string quote;   ///< the paper's words
  std::string metric;  ///< retention, retention_after_warmup, robustness, clean, diff, diff_late
  std::string a, b;    ///< conditions compared: a <relation> b
  Relation relation = Relation::kGreater;
  double margin = 0;  ///< equivalence margin (kEquivalent only)
};

/// Every ordering the text states, with its line; retention claims appear twice, over all
/// episodes and over the episodes after the expert-only warm-up.
std::vector<Claim> paper_claims();

/// Equivalence margin of a metric (see the header comment).
double equivalence_margin(const std::string& metric);

struct ClaimResult {
  Claim claim;
  std::string scope;  ///< a task, or "all" (pooled)
  int n = 0;          ///< pairs
  double mean_a = 0, mean_b = 0, diff = 0, ci_lo = 0, ci_hi = 0;
  double p = 1;  ///< two-sided signed-rank p (directional) or TOST p (equivalence)
  double p_two_sided = 1;
  double p_adjusted = 1;  ///< Holm over the family
  std::string verdict;    ///< reproduced, not reproduced, inconclusive, no data
};

inline constexpr double kClaimsAlpha = 0.05;
inline constexpr int kBootstrapResamples = 10000;

/// A measured quantity that can explain a claim row's verdict, on the same paired seeds: for a
/// retention or Diff row the agent's share of a^c and the warm-up, for a robustness row the
/// undisturbed score, what the disturbance costs and the imitation error.
struct ClaimCause {
  std::string claim;    ///< the claim row's id
  std::string scope;    ///< its task, or "all"
  std::string verdict;  ///< the claim row's verdict
  /// For the claim row itself: the sd over seeds of the paired difference, and the seeds that a
  /// paired test at the strictest Holm level (alpha / rows) would need for 80 % power at the
  /// observed mean difference (normal approximation; NaN when the difference is 0).
  double claim_diff_sd = 0, seeds_needed = 0;
  /// Robustness rows: the share of the paired difference's variance over seeds that the
  /// evaluation episodes' sampling alone accounts for (mean of a's and b's sampling variances
  /// over the variance of a - b). Near 1 or above: more evaluation episodes, not more seeds,
  /// would sharpen the row. NaN for the other metrics.
  double eval_noise_share = 0;
  std::string mediator;  ///< a metric of RunData (see mediators_of)
  int n = 0;
  double mean_a = 0, mean_b = 0, diff = 0, ci_lo = 0, ci_hi = 0;
  double p_two_sided = 1;  ///< Wilcoxon signed-rank, not adjusted: descriptive
};

/// The mediators reported for a claim metric.
std::vector<std::string> mediators_of(const std::string& claim_metric);

/// For every row of `results` that is not reproduced (and has data): its mediators' paired
/// differences. Descriptive: these p-values are not part of the claims' family.
std::vector<ClaimCause> explain_claims(const StudyData& data,
                                       const std::vector<ClaimResult>& results,
                                       double alpha = kClaimsAlpha);
Table causes_table(const std::vector<ClaimCause>& causes);
std::string causes_markdown(const std::vector<ClaimCause>& causes);

/// A run's value of a metric: retention, retention_after_warmup, robustness, clean, diff,
/// diff_late, expert_share, warmup_episodes, imitation_error, disturbance_cost,
/// robustness_sampling_var (NaN for an unknown name).
double run_metric(const RunData& r, const std::string& metric);

/// The value of `metric` for `method` per seed (ascending): on one task, or pooled (`scope`
/// "all": the seed's mean over `tasks`). Seeds without a finite value (one missing task is enough
/// when pooled) are left out.
std::map<std::uint64_t, double> seed_values(const StudyData& data, const std::string& metric,
                                            const std::string& method, const std::string& scope,
                                            const std::vector<std::string>& tasks);
/// The values of the seeds that both `a` and `b` have, in ascending seed order.
void pair_up(const std::map<std::uint64_t, double>& a, const std::map<std::uint64_t, double>& b,
             std::vector<double>& va, std::vector<double>& vb);

/// What every table of the report says of paired values a - b: the means, the mean difference,
/// its percentile bootstrap interval (kBootstrapResamples, resampled with `seed`) and the
/// two-sided signed-rank p. NaN (p 1) without pairs.
struct PairedSummary {
  int n = 0;
  double mean_a = 0, mean_b = 0, diff = 0, ci_lo = 0, ci_hi = 0;
  double p_two_sided = 1;
  std::vector<double> d;  ///< the differences a - b
};
PairedSummary summarize_pairs(const std::vector<double>& va, const std::vector<double>& vb,
                              std::uint64_t seed);

/// Test every claim on every task of the study and pooled.
std::vector<ClaimResult> evaluate_claims(const StudyData& data, double alpha = kClaimsAlpha);
Table claims_table(const std::vector<ClaimResult>& results);
std::string claims_markdown(const std::vector<ClaimResult>& results);

}  // namespace cubedagger::study
