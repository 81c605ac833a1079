// Tests of the paper's claims on a study: the signed-rank test, the bootstrap interval, the
// claim list and the verdicts.

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "cubedagger/cli/claims.hpp"

namespace cubedagger::cli {
namespace {

TEST(Wilcoxon, ExactNullDistribution) {
  // All five differences positive: W+ = 15 has probability 1 / 32 under the null.
  EXPECT_NEAR(wilcoxon_signed_rank_p({1, 2, 3, 4, 5}, +1), 1.0 / 32, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank_p({1, 2, 3, 4, 5}, -1), 1.0, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank_p({1, 2, 3, 4, 5}), 2.0 / 32, 1e-15);
  // W+ = 2 + 3 + 5 + 6 = 16 of 21: P(W+ >= 16) = 10 / 64 (the subsets of {1..6} summing to at
  // most 5), two-sided 0.3125 as in the tables.
  EXPECT_NEAR(wilcoxon_signed_rank_p({-1, 2, 3, -4, 5, 6}, +1), 10.0 / 64, 1e-15);
  EXPECT_NEAR(wilcoxon_signed_rank_p({-1, 2, 3, -4, 5, 6}), 0.3125, 1e-15);
  // The sign of every difference flipped mirrors the one-sided values.
  EXPECT_NEAR(wilcoxon_signed_rank_p({1, -2, -3, 4, -5, -6}, -1), 10.0 / 64, 1e-15);
}

TEST(Wilcoxon, ZerosAreDroppedAndTiesUseTheNormalApproximation) {
  EXPECT_EQ(wilcoxon_signed_rank_p({0, 0, 0}), 1.0);
  EXPECT_EQ(wilcoxon_signed_rank_p({}), 1.0);
  EXPECT_NEAR(wilcoxon_signed_rank_p({0, 1, 2, 3, 4, 5}, +1), 1.0 / 32, 1e-15);
  // Ten equal differences: W+ = 55, mean 27.5, variance 96.25 - 990 / 48; z = 3.105.
  const double p = wilcoxon_signed_rank_p(std::vector<double>(10, 1.0));
  const double z = (55 - 27.5 - 0.5) / std::sqrt(96.25 - 990.0 / 48);
  EXPECT_NEAR(p, std::erfc(z / std::sqrt(2.0)), 1e-12);
  EXPECT_LT(p, 0.005);
  // NaN differences are ignored, not counted.
  EXPECT_NEAR(wilcoxon_signed_rank_p({1, 2, std::nan(""), 3, 4, 5}, +1), 1.0 / 32, 1e-15);
}

TEST(Bootstrap, DeterministicIntervalAroundTheMean) {
  const std::vector<double> d{0.1, 0.4, -0.2, 0.3, 0.5, 0.0, 0.2, 0.35};
  double lo = 0, hi = 0, lo2 = 0, hi2 = 0;
  bootstrap_mean_ci(d, 0.95, 4000, 7, lo, hi);
  bootstrap_mean_ci(d, 0.95, 4000, 7, lo2, hi2);
  EXPECT_EQ(lo, lo2);
  EXPECT_EQ(hi, hi2);
  const double mean = 0.20625;
  EXPECT_LT(lo, mean);
  EXPECT_GT(hi, mean);
  EXPECT_GT(lo, -0.2);
  EXPECT_LT(hi, 0.5);
  bootstrap_mean_ci(std::vector<double>(5, 0.3), 0.95, 100, 1, lo, hi);
  EXPECT_DOUBLE_EQ(lo, 0.3);
  EXPECT_DOUBLE_EQ(hi, 0.3);
  bootstrap_mean_ci({}, 0.95, 100, 1, lo, hi);
  EXPECT_TRUE(std::isnan(lo) && std::isnan(hi));
}

TEST(Claims, EveryClaimNamesItsLinesAndConditions) {
  const auto claims = paper_claims();
  EXPECT_GE(claims.size(), 15u);
  std::set<std::string> ids;
  const std::set<std::string> conditions{"EV1", "EV2", "C1", "C2", "C3"};
  for (const auto& c : claims) {
    EXPECT_FALSE(c.lines.empty()) << c.id;
    EXPECT_FALSE(c.quote.empty()) << c.id;
    EXPECT_TRUE(conditions.count(c.a) && conditions.count(c.b)) << c.id;
    EXPECT_TRUE(ids.insert(c.id).second) << "duplicate " << c.id;
    if (c.relation == Relation::kEquivalent) {
      EXPECT_GT(c.margin, 0) << c.id;
    }
  }
  // The central claims are there, retention both over all episodes and after the warm-up.
  for (const char* id :
       {"robustness C1 > EV2", "robustness C3 > C2", "robustness C2 ~ EV1", "retention C1 ~ EV2",
        "retention_after_warmup C1 ~ EV2", "retention EV1 < EV2", "diff EV1 > EV2"}) {
    EXPECT_TRUE(ids.count(id)) << id;
  }
}

// A synthetic study: `seeds` seeds on two tasks; every metric of C3 is `c3_shift` above C2's,
// C1 equals EV2 exactly, and the other conditions differ by seed-dependent noise.
StudyData synthetic(int seeds, double c3_shift) {
  StudyData data;
  data.tasks = {"t1", "t2"};
  data.methods = {"EV1", "EV2", "C1", "C2", "C3"};
  for (const auto& task : data.tasks) {
    for (int s = 0; s < seeds; ++s) {
      const double noise = 0.05 * std::sin(1.7 * s + (task == "t1" ? 0.0 : 2.0));
      for (const auto& m : data.methods) {
        RunData r;
        r.task = task;
        r.method = m;
        r.seed = static_cast<std::uint64_t>(s);
        double base = 0.5 + noise;
        if (m == "EV1") base += 0.02 * std::cos(3.1 * s);
        if (m == "C2") base += 0.1;
        if (m == "C3") base += 0.1 + c3_shift + 0.01 * std::sin(5.3 * s);
        r.retention = r.retention_after_warmup = r.robustness = r.clean = base;
        r.diff_mean = r.diff_late = base;
        data.runs.push_back(r);
      }
    }
  }
  return data;
}

const ClaimResult& find(const std::vector<ClaimResult>& results, const std::string& id,
                        const std::string& scope) {
  for (const auto& r : results) {
    if (r.claim.id == id && r.scope == scope) return r;
  }
  throw std::runtime_error("no row " + id + " / " + scope);
}

TEST(Claims, VerdictsFollowTheStatedRule) {
  const auto results = evaluate_claims(synthetic(21, 0.2));
  const auto& c3 = find(results, "robustness C3 > C2", "all");
  EXPECT_EQ(c3.n, 21);
  EXPECT_NEAR(c3.diff, 0.2, 0.01);
  EXPECT_LT(c3.ci_lo, c3.diff);
  EXPECT_GT(c3.ci_hi, c3.diff);
  EXPECT_GT(c3.ci_lo, 0.15);
  EXPECT_EQ(c3.verdict, "reproduced");
  EXPECT_GE(c3.p_adjusted, c3.p);
  // C1 equals EV2 on every seed: within any margin.
  EXPECT_EQ(find(results, "retention C1 ~ EV2", "t1").verdict, "reproduced");
  // C2 is 0.1 above EV1 while the claim says C2 < EV1 for Diff: contradicted.
  EXPECT_EQ(find(results, "diff C2 < EV1", "all").verdict, "not reproduced");
  // C3 below C2 now: "C3 > C2" is not reproduced, "C3 < C2" (retention) is.
  const auto reversed = evaluate_claims(synthetic(21, -0.2));
  EXPECT_EQ(find(reversed, "robustness C3 > C2", "t2").verdict, "not reproduced");
  EXPECT_EQ(find(reversed, "retention C3 < C2", "t2").verdict, "reproduced");
  // Three seeds cannot decide anything at this family size.
  for (const auto& r : evaluate_claims(synthetic(3, 0.2))) {
    EXPECT_EQ(r.verdict, "inconclusive") << r.claim.id << " " << r.scope;
  }
  // Tables: one row per claim and scope (two tasks + pooled).
  EXPECT_EQ(claims_table(results).rows(), 3 * paper_claims().size());
  const std::string md = claims_markdown(results);
  EXPECT_NE(md.find("Holm"), std::string::npos);
  EXPECT_NE(md.find("line 482"), std::string::npos);
}

TEST(Claims, MissingConditionsGiveNoData) {
  StudyData data = synthetic(5, 0.2);
  std::erase_if(data.runs, [](const RunData& r) { return r.method == "EV1"; });
  const auto results = evaluate_claims(data);
  EXPECT_EQ(find(results, "robustness EV1 > EV2", "all").verdict, "no data");
  EXPECT_EQ(find(results, "robustness EV1 > EV2", "all").n, 0);
}

}  // namespace
}  // namespace cubedagger::cli
