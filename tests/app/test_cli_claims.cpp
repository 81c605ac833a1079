// Tests of the paper's claims on a study: the signed-rank test, the bootstrap interval, the
// claim list and the verdicts.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "cubedagger/study/claims.hpp"
#include "cubedagger/study/departure.hpp"

namespace cubedagger::study {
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

TEST(Holm, StepDownAdjustmentKeepsTheOrderOfItsInput) {
  const std::vector<double> adjusted = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adjusted.size(), 4u);
  EXPECT_DOUBLE_EQ(adjusted[0], 0.03);                // 3 x 0.01
  EXPECT_DOUBLE_EQ(adjusted[1], 0.06);                // max(0.06, 1 x 0.04): monotone
  EXPECT_DOUBLE_EQ(adjusted[2], 0.06);                // 2 x 0.03
  EXPECT_DOUBLE_EQ(adjusted[3], 0.02);                // 4 x 0.005
  EXPECT_DOUBLE_EQ(holm_adjust({0.5, 0.9})[1], 1.0);  // capped at 1
  EXPECT_TRUE(holm_adjust({}).empty());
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

// C3's robustness is below C2's only because its undisturbed policy is worse: the explanation
// names that mediator, with the disturbance's cost equal, and reproduced rows get no entry.
TEST(Claims, CausesDecomposeAFailedRobustnessClaim) {
  StudyData data = synthetic(21, 0.0);
  for (auto& r : data.runs) {
    r.disturbance_cost = 0.1 + 0.01 * std::sin(2.3 * double(r.seed));
    r.imitation_error = 0.05;
    r.expert_share_mean = r.method == "EV1" ? 0.2 : 0.6;
    r.warmup_episodes = 5;
    r.robustness_sampling_var = 1e-5;
    if (r.method == "C3") {
      r.clean -= 0.2;
      r.robustness = r.clean - r.disturbance_cost;
    } else if (r.method == "C2") {
      r.robustness = r.clean - r.disturbance_cost;
    }
  }
  const auto results = evaluate_claims(data);
  ASSERT_EQ(find(results, "robustness C3 > C2", "all").verdict, "not reproduced");
  const auto causes = explain_claims(data, results);
  std::map<std::string, ClaimCause> of_c3;
  for (const auto& c : causes) {
    EXPECT_NE(c.verdict, "reproduced") << c.claim;
    EXPECT_NE(c.verdict, "no data") << c.claim;
    if (c.claim == "robustness C3 > C2" && c.scope == "all") of_c3[c.mediator] = c;
  }
  ASSERT_EQ(of_c3.size(), 3u);
  EXPECT_NEAR(of_c3["clean"].diff, -0.2, 0.02);
  EXPECT_LT(of_c3["clean"].ci_hi, 0);
  EXPECT_LT(of_c3["clean"].p_two_sided, 1e-3);
  EXPECT_NEAR(of_c3["disturbance_cost"].diff, 0.0, 1e-12);
  EXPECT_EQ(of_c3["disturbance_cost"].p_two_sided, 1.0);
  EXPECT_EQ(of_c3["clean"].n, 21);
  // Pooled over two tasks a seed's sampling variance is (1e-5 + 1e-5) / 4 per condition.
  const double sd = of_c3["clean"].claim_diff_sd;
  EXPECT_GT(sd, 0);
  EXPECT_NEAR(of_c3["clean"].eval_noise_share, 2 * 0.5e-5 / (sd * sd), 1e-9);
  for (const auto& c : causes) {
    if (c.claim.rfind("robustness", 0) != 0) {
      EXPECT_TRUE(std::isnan(c.eval_noise_share));
    }
  }
  // A large effect still needs the seeds the signed-rank test needs to reach alpha / rows.
  const double rows = double(results.size());
  EXPECT_GE(of_c3["clean"].seeds_needed, std::ceil(std::log2(2 * rows / kClaimsAlpha)));
  const std::string md = causes_markdown(causes);
  EXPECT_NE(md.find("disturbance_cost"), std::string::npos);
  EXPECT_EQ(causes_table(causes).rows(), causes.size());
}

// The loader's mediators from a run's files: the warm-up ends at the first episode in which the
// agent's share reaches kAgentActsShare (a share of 4e-8 is the expert's action), the imitation
// error is the clean evaluation's expert_diff, and the disturbance's cost is over the clean
// baselines' range.
TEST(Claims, LoaderMeasuresWarmupShareImitationAndDisturbanceCost) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("cubedagger-claims-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  auto write = [](const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
  };
  for (const char* actor : {"expert", "zero"}) {
    const fs::path b = dir / "baselines" / "t" / actor;
    const bool expert = std::string(actor) == "expert";
    write(b / "eval.csv", std::string("episode,disturbed,score\n0,0,") + (expert ? "10" : "0") +
                              "\n1,1," + (expert ? "8" : "-2") + "\n");
    write(b / "DONE", "finished\n");
  }
  const fs::path run = dir / "runs" / "t" / "C2" / "seed-0";
  write(run / "metrics.csv",
        "episode,score,diff,expert_share\n0,10,0,0.99999996\n1,10,0,0.9995\n2,6,0.1,0.5\n"
        "3,8,0.1,0.7\n");
  write(run / "eval.csv",
        "episode,disturbed,score,expert_diff\n0,0,9,0.02\n1,0,7,0.04\n2,1,4,0.5\n");
  write(run / "DONE", "finished\n");
  const StudyData data = load_study(dir);
  ASSERT_EQ(data.runs.size(), 1u);
  const RunData& r = data.runs[0];
  EXPECT_EQ(r.warmup_episodes, 2);
  EXPECT_DOUBLE_EQ(r.retention_after_warmup_raw, 7.0);
  EXPECT_NEAR(r.expert_share_mean, (0.99999996 + 0.9995 + 0.5 + 0.7) / 4, 1e-12);
  EXPECT_NEAR(r.imitation_error, 0.03, 1e-12);  // clean episodes only
  EXPECT_NEAR(r.disturbance_cost, (8.0 - 4.0) / 10.0, 1e-12);
  EXPECT_NEAR(r.clean, 0.8, 1e-12);
  // One disturbed episode: no sampling variance can be estimated.
  EXPECT_TRUE(std::isnan(r.robustness_sampling_var));
  fs::remove_all(dir);
}

// A departure that lowers C3's robustness by 0.1 on every seed is found (and Holm keeps it);
// the unchanged conditions and metrics are not flagged.
TEST(Claims, DepartureEffectsArePairedBySeed) {
  const StudyData base = synthetic(21, 0.2);
  StudyData departure = base;
  for (auto& r : departure.runs) {
    if (r.method == "C3") r.robustness -= 0.1 + 0.01 * std::cos(double(r.seed));
  }
  std::erase_if(departure.runs, [](const RunData& r) { return r.method == "EV1"; });
  departure.methods = {"EV2", "C1", "C2", "C3"};
  const auto effects = compare_studies(departure, base);
  // 4 shared conditions x 6 metrics x (2 tasks + pooled).
  EXPECT_EQ(effects.size(), 4u * departure_metrics().size() * 3u);
  for (const auto& e : effects) {
    EXPECT_EQ(e.n, 21) << e.method << " " << e.metric << " " << e.scope;
    EXPECT_NE(e.method, "EV1");
    if (e.method == "C3" && e.metric == "robustness") {
      EXPECT_NEAR(e.diff, -0.1, 0.02) << e.scope;
      EXPECT_LT(e.p_adjusted, kClaimsAlpha) << e.scope;
      EXPECT_LT(e.ci_hi, 0) << e.scope;
    } else {
      EXPECT_EQ(e.diff, 0.0) << e.method << " " << e.metric << " " << e.scope;
      EXPECT_EQ(e.p_adjusted, 1.0) << e.method << " " << e.metric << " " << e.scope;
    }
  }
  const std::string md = departure_markdown(effects, "paper-study");
  EXPECT_NE(md.find("paper-study"), std::string::npos);
  EXPECT_NE(md.find("| all | C3 | robustness | 21 |"), std::string::npos) << md;
  EXPECT_NE(md.find("changed"), std::string::npos);
  EXPECT_EQ(departure_table(effects).rows(), effects.size());
  // Nothing shared: nothing to compare.
  StudyData other = base;
  for (auto& r : other.runs) r.task = "elsewhere";
  other.tasks = {"elsewhere"};
  EXPECT_TRUE(compare_studies(other, base).empty());
}

TEST(Claims, MissingConditionsGiveNoData) {
  StudyData data = synthetic(5, 0.2);
  std::erase_if(data.runs, [](const RunData& r) { return r.method == "EV1"; });
  const auto results = evaluate_claims(data);
  EXPECT_EQ(find(results, "robustness EV1 > EV2", "all").verdict, "no data");
  EXPECT_EQ(find(results, "robustness EV1 > EV2", "all").n, 0);
}

}  // namespace
}  // namespace cubedagger::study
