#include "cubedagger/study/claims.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "cubedagger/random.hpp"

namespace cubedagger::study {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Claim make(std::string lines, std::string quote, std::string metric, std::string a, Relation r,
           std::string b) {
  Claim c;
  c.lines = std::move(lines);
  c.quote = std::move(quote);
  c.metric = std::move(metric);
  c.a = std::move(a);
  c.b = std::move(b);
  c.relation = r;
  c.margin = r == Relation::kEquivalent ? equivalence_margin(c.metric) : 0.0;
  const char* op = r == Relation::kGreater ? " > " : r == Relation::kLess ? " < " : " ~ ";
  c.id = c.metric + " " + c.a + op + c.b;
  return c;
}

}  // namespace

double run_metric(const RunData& r, const std::string& metric) {
  if (metric == "retention") return r.retention;
  if (metric == "retention_after_warmup") return r.retention_after_warmup;
  if (metric == "robustness") return r.robustness;
  if (metric == "clean") return r.clean;
  if (metric == "diff") return r.diff_mean;
  if (metric == "diff_late") return r.diff_late;
  if (metric == "expert_share") return r.expert_share_mean;
  if (metric == "warmup_episodes") return r.warmup_episodes;
  if (metric == "imitation_error") return r.imitation_error;
  if (metric == "disturbance_cost") return r.disturbance_cost;
  if (metric == "robustness_sampling_var") return r.robustness_sampling_var;
  return kNaN;
}

std::map<std::uint64_t, double> seed_values(const StudyData& data, const std::string& metric,
                                            const std::string& method, const std::string& scope,
                                            const std::vector<std::string>& tasks) {
  std::map<std::string, std::map<std::uint64_t, double>> by_task;  // task -> seed -> value
  for (const auto& r : data.runs) {
    if (r.method == method) by_task[r.task][r.seed] = run_metric(r, metric);
  }
  auto value = [&](const std::string& task, std::uint64_t seed) {
    auto it = by_task.find(task);
    if (it == by_task.end()) return kNaN;
    auto jt = it->second.find(seed);
    return jt == it->second.end() ? kNaN : jt->second;
  };
  std::set<std::uint64_t> seeds;
  for (const auto& [task, values] : by_task) {
    for (const auto& [seed, v] : values) seeds.insert(seed);
  }
  std::map<std::uint64_t, double> out;
  for (const std::uint64_t seed : seeds) {
    double v = 0;
    if (scope == "all") {
      for (const auto& t : tasks) v += value(t, seed);
      v /= double(tasks.size());
    } else {
      v = value(scope, seed);
    }
    if (std::isfinite(v)) out[seed] = v;
  }
  return out;
}

void pair_up(const std::map<std::uint64_t, double>& a, const std::map<std::uint64_t, double>& b,
             std::vector<double>& va, std::vector<double>& vb) {
  va.clear();
  vb.clear();
  for (const auto& [seed, x] : a) {
    auto it = b.find(seed);
    if (it == b.end()) continue;
    va.push_back(x);
    vb.push_back(it->second);
  }
}

namespace {

// Paired values of `metric` for conditions a and b over the seeds both have, on one task or
// pooled over the study's tasks.
void paired_values(const StudyData& data, const std::string& metric, const std::string& a,
                   const std::string& b, const std::string& scope, std::vector<double>& va,
                   std::vector<double>& vb) {
  pair_up(seed_values(data, metric, a, scope, data.tasks),
          seed_values(data, metric, b, scope, data.tasks), va, vb);
}

}  // namespace

PairedSummary summarize_pairs(const std::vector<double>& va, const std::vector<double>& vb,
                              std::uint64_t seed) {
  PairedSummary out;
  out.n = static_cast<int>(va.size());
  if (out.n == 0) {
    out.mean_a = out.mean_b = out.diff = out.ci_lo = out.ci_hi = kNaN;
    return out;
  }
  out.d.resize(va.size());
  for (std::size_t i = 0; i < va.size(); ++i) out.d[i] = va[i] - vb[i];
  out.mean_a = stat_of(va).mean;
  out.mean_b = stat_of(vb).mean;
  out.diff = stat_of(out.d).mean;
  bootstrap_mean_ci(out.d, 0.95, kBootstrapResamples, seed, out.ci_lo, out.ci_hi);
  out.p_two_sided = wilcoxon_signed_rank_p(out.d, 0);
  return out;
}

double equivalence_margin(const std::string& metric) {
  if (metric == "retention" || metric == "retention_after_warmup") return 0.05;
  if (metric == "robustness" || metric == "clean") return 0.10;
  return 0.01;  // Diff
}

std::vector<Claim> paper_claims() {
  std::vector<Claim> c;
  const auto G = Relation::kGreater, L = Relation::kLess, E = Relation::kEquivalent;
  c.push_back(make("462", "EV1 frequently performed actions different from those of the experts",
                   "diff", "EV1", G, "EV2"));
  for (const char* m : {"retention", "retention_after_warmup"}) {
    c.push_back(make("462, 479",
                     "[EV1 ...] causing large drops in the scores; EV1 caused a significant "
                     "performance degradation, while EV2 almost maintained the expert's control "
                     "performance",
                     m, "EV1", L, "EV2"));
  }
  c.push_back(make("467", "C1 did not change much from EV2", "diff", "C1", E, "EV2"));
  c.push_back(make("468", "[C2's] exploratory behavior was between those of EV1 and EV2", "diff",
                   "C2", G, "EV2"));
  c.push_back(make("468", "[C2's] exploratory behavior was between those of EV1 and EV2", "diff",
                   "C2", L, "EV1"));
  for (const char* m : {"retention", "retention_after_warmup"}) {
    c.push_back(make("469, 483",
                     "the score did not decrease much; C2, which has the better retention than "
                     "EV1",
                     m, "C2", G, "EV1"));
  }
  c.push_back(
      make("470", "C3 made [|a - a^c|] remain for longer period", "diff_late", "C3", G, "C2"));
  for (const char* m : {"retention", "retention_after_warmup"}) {
    c.push_back(
        make("471", "The noise also caused a slight decrease in the score", m, "C3", L, "C2"));
    c.push_back(
        make("471", "[the decrease was] not as much as in the case of EV1", m, "C3", G, "EV1"));
    c.push_back(make("480", "the control performance degraded with each proposed modification", m,
                     "C2", L, "C1"));
    c.push_back(make("482", "with the similar retention to EV2, C1 [...]", m, "C1", E, "EV2"));
  }
  c.push_back(make("481",
                   "the robustness should be inversely proportional to the retention, and this "
                   "is the case when looking at EV1 and EV2",
                   "robustness", "EV1", G, "EV2"));
  c.push_back(make("482", "C1 was clearly more robust [than EV2]", "robustness", "C1", G, "EV2"));
  c.push_back(make("483", "C2 [...] achieved the same level of robustness [as EV1]", "robustness",
                   "C2", E, "EV1"));
  c.push_back(
      make("483", "C3 achieved even better robustness [than C2]", "robustness", "C3", G, "C2"));
  return c;
}

std::vector<ClaimResult> evaluate_claims(const StudyData& data, double alpha) {
  std::vector<ClaimResult> out;
  std::vector<std::string> scopes = data.tasks;
  if (data.tasks.size() > 1) scopes.push_back("all");
  std::uint64_t row_seed = 0;
  for (const Claim& claim : paper_claims()) {
    for (const auto& scope : scopes) {
      ClaimResult res;
      res.claim = claim;
      res.scope = scope;
      std::vector<double> va, vb;
      paired_values(data, claim.metric, claim.a, claim.b, scope, va, vb);
      ++row_seed;
      const PairedSummary pr = summarize_pairs(va, vb, Rng::derive(0x636c61696dULL, row_seed));
      res.n = pr.n;
      res.mean_a = pr.mean_a;
      res.mean_b = pr.mean_b;
      res.diff = pr.diff;
      res.ci_lo = pr.ci_lo;
      res.ci_hi = pr.ci_hi;
      res.p_two_sided = pr.p_two_sided;
      if (res.n == 0) {
        res.verdict = "no data";
        out.push_back(res);
        continue;
      }
      if (claim.relation == Relation::kEquivalent) {
        std::vector<double> up(pr.d), down(pr.d);
        for (auto& x : up) x += claim.margin;    // H1: d > -margin
        for (auto& x : down) x -= claim.margin;  // H1: d < +margin
        res.p = std::max(wilcoxon_signed_rank_p(up, +1), wilcoxon_signed_rank_p(down, -1));
      } else {
        res.p = res.p_two_sided;
      }
      out.push_back(res);
    }
  }
  // Holm over every row that has data.
  std::vector<std::size_t> idx;
  std::vector<double> ps;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i].verdict == "no data") continue;
    idx.push_back(i);
    ps.push_back(out[i].p);
  }
  const std::vector<double> adjusted = holm_adjust(ps);
  for (std::size_t r = 0; r < idx.size(); ++r) out[idx[r]].p_adjusted = adjusted[r];
  const double m = static_cast<double>(idx.size());
  for (std::size_t i : idx) {
    ClaimResult& res = out[i];
    const Claim& c = res.claim;
    if (c.relation == Relation::kEquivalent) {
      const bool outside = res.ci_lo > c.margin || res.ci_hi < -c.margin;
      if (res.p_adjusted < alpha) {
        res.verdict = "reproduced";
      } else if (std::min(1.0, m * res.p_two_sided) < alpha && outside) {
        res.verdict = "not reproduced";
      } else {
        res.verdict = "inconclusive";
      }
    } else {
      const bool claimed_sign = c.relation == Relation::kGreater ? res.diff > 0 : res.diff < 0;
      if (res.p_adjusted < alpha) {
        res.verdict = claimed_sign ? "reproduced" : "not reproduced";
      } else {
        res.verdict = "inconclusive";
      }
    }
  }
  return out;
}

std::vector<std::string> mediators_of(const std::string& claim_metric) {
  if (claim_metric == "robustness") return {"clean", "disturbance_cost", "imitation_error"};
  if (claim_metric == "clean") return {"imitation_error"};
  if (claim_metric == "retention" || claim_metric == "retention_after_warmup")
    return {"expert_share", "warmup_episodes", "diff"};
  return {"expert_share"};  // diff, diff_late
}

std::vector<ClaimCause> explain_claims(const StudyData& data,
                                       const std::vector<ClaimResult>& results, double alpha) {
  std::vector<ClaimCause> out;
  int rows = 0;
  for (const auto& r : results) rows += r.verdict != "no data";
  const double z = normal_upper_quantile(0.5 * alpha / std::max(1, rows)) +
                   normal_upper_quantile(0.2);  // two-sided strictest Holm level, 80 % power
  std::uint64_t row_seed = 0;
  for (const auto& r : results) {
    if (r.verdict == "no data" || r.verdict == "reproduced") continue;
    std::vector<double> va, vb;
    paired_values(data, r.claim.metric, r.claim.a, r.claim.b, r.scope, va, vb);
    std::vector<double> d(va.size());
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = va[i] - vb[i];
    const Stat sd = stat_of(d);
    // Never fewer than the signed-rank test needs to reach that level at all: its smallest
    // two-sided p with n pairs is 2 / 2^n.
    const double fewest = std::ceil(std::log2(2.0 * std::max(1, rows) / alpha));
    const double needed =
        sd.mean != 0 ? std::max(fewest, std::ceil(std::pow(z * sd.std / std::abs(sd.mean), 2.0)))
                     : kNaN;
    double noise_share = kNaN;
    if (r.claim.metric == "robustness") {
      std::vector<double> sa, sb;
      paired_values(data, "robustness_sampling_var", r.claim.a, r.claim.b, r.scope, sa, sb);
      // Pooled, a seed's value is a mean over the tasks: its sampling variance is the tasks'
      // mean over their number.
      const double tasks = r.scope == "all" ? double(data.tasks.size()) : 1.0;
      if (!sa.empty() && sd.std > 0)
        noise_share = (stat_of(sa).mean + stat_of(sb).mean) / tasks / (sd.std * sd.std);
    }
    for (const auto& mediator : mediators_of(r.claim.metric)) {
      ClaimCause c;
      c.claim = r.claim.id;
      c.scope = r.scope;
      c.verdict = r.verdict;
      c.claim_diff_sd = sd.std;
      c.seeds_needed = needed;
      c.eval_noise_share = noise_share;
      c.mediator = mediator;
      paired_values(data, mediator, r.claim.a, r.claim.b, r.scope, va, vb);
      ++row_seed;
      const PairedSummary pr = summarize_pairs(va, vb, Rng::derive(0x6361757365ULL, row_seed));
      c.n = pr.n;
      c.mean_a = pr.mean_a;
      c.mean_b = pr.mean_b;
      c.diff = pr.diff;
      c.ci_lo = pr.ci_lo;
      c.ci_hi = pr.ci_hi;
      c.p_two_sided = pr.n > 0 ? pr.p_two_sided : kNaN;
      out.push_back(c);
    }
  }
  return out;
}

Table causes_table(const std::vector<ClaimCause>& causes) {
  Table t({"claim", "scope", "verdict", "claim_diff_sd", "seeds_needed", "eval_noise_share",
           "mediator", "n", "mean_a", "mean_b", "diff", "ci95_lo", "ci95_hi", "p_two_sided"});
  for (const auto& c : causes) {
    t.add_row({c.claim, c.scope, c.verdict, fmt(c.claim_diff_sd), fmt(c.seeds_needed),
               fmt(c.eval_noise_share), c.mediator, std::to_string(c.n), fmt(c.mean_a),
               fmt(c.mean_b), fmt(c.diff), fmt(c.ci_lo), fmt(c.ci_hi), fmt(c.p_two_sided)});
  }
  return t;
}

std::string causes_markdown(const std::vector<ClaimCause>& causes) {
  std::ostringstream o;
  o << "For every claim row that is not reproduced (claims.md), the quantities that can explain "
       "it, on the same paired seeds: a - b, its 95 % bootstrap interval and an unadjusted "
       "two-sided Wilcoxon p (descriptive, outside the claims' family). Mediators: expert_share "
       "= the expert's mean share of a^c while teaching; warmup_episodes = episodes before the "
       "agent's share first reaches "
    << kAgentActsShare
    << "; diff = mean |a - a^c|; clean = the trained policy alone, undisturbed; "
       "disturbance_cost = (clean - disturbed score) over the expert's margin over the zero "
       "action; imitation_error = mean |a - a^expert| of the policy alone on the states it "
       "visits, undisturbed. 'sd' is the seeds' sd of the claim's own paired difference and "
       "'seeds for 80 %' the seeds a paired test at the strictest Holm level would need to "
       "detect the observed difference with 80 % power (normal approximation, and never fewer than "
       "the signed-rank test needs to reach that level at all). 'eval noise' (robustness rows) "
       "is the share of that sd's square that the evaluation episodes' sampling alone accounts "
       "for: near 1, more evaluation episodes per policy, not more seeds, would decide the "
       "row.\n\n"
    << "| claim | scope | verdict | sd | seeds for 80 % | eval noise | mediator | n | a | b | "
       "diff [95 % CI] | p |\n"
    << "|---|---|---|---:|---:|---:|---|---:|---:|---:|---|---:|\n";
  for (const auto& c : causes) {
    o << "| " << c.claim << " | " << c.scope << " | " << c.verdict << " | " << std::fixed
      << std::setprecision(3) << c.claim_diff_sd << " | ";
    if (std::isfinite(c.seeds_needed))
      o << std::setprecision(0) << c.seeds_needed;
    else
      o << "-";
    o << " | ";
    if (std::isfinite(c.eval_noise_share))
      o << std::setprecision(2) << c.eval_noise_share;
    else
      o << "-";
    o << " | " << c.mediator << " | " << c.n << " | ";
    if (c.n == 0) {
      o << "| | | |\n";
      continue;
    }
    o << std::setprecision(3) << c.mean_a << " | " << c.mean_b << " | " << c.diff << " [" << c.ci_lo
      << ", " << c.ci_hi << "] | " << std::defaultfloat << std::setprecision(2) << c.p_two_sided
      << " |\n";
  }
  return o.str();
}

Table claims_table(const std::vector<ClaimResult>& results) {
  Table t({"claim", "paper_lines", "metric", "a", "relation", "b", "margin", "scope", "n", "mean_a",
           "mean_b", "diff", "ci95_lo", "ci95_hi", "p", "p_two_sided", "p_holm", "verdict"});
  for (const auto& r : results) {
    const char* rel = r.claim.relation == Relation::kGreater ? ">"
                      : r.claim.relation == Relation::kLess  ? "<"
                                                             : "~";
    std::string lines = r.claim.lines;
    std::replace(lines.begin(), lines.end(), ',', '/');
    lines.erase(std::remove(lines.begin(), lines.end(), ' '), lines.end());
    t.add_row({r.claim.id, lines, r.claim.metric, r.claim.a, rel, r.claim.b, fmt(r.claim.margin),
               r.scope, std::to_string(r.n), fmt(r.mean_a), fmt(r.mean_b), fmt(r.diff),
               fmt(r.ci_lo), fmt(r.ci_hi), fmt(r.p), fmt(r.p_two_sided), fmt(r.p_adjusted),
               r.verdict});
  }
  return t;
}

std::string claims_markdown(const std::vector<ClaimResult>& results) {
  std::ostringstream o;
  o << "Orderings the paper's text states (lines of its LaTeX source), tested per task and pooled "
       "(each seed's mean over the tasks). diff = mean over seeds of a - b; 95 % percentile "
       "bootstrap interval ("
    << kBootstrapResamples
    << " resamples); p = two-sided Wilcoxon signed-rank (for ~: the larger of the two one-sided "
       "tests against the margin); Holm over all "
    << results.size() << " rows, family-wise alpha " << kClaimsAlpha
    << ". Margins: Retention 0.05, Robustness 0.10, Diff 0.01.\n\n";
  std::vector<std::string> seen;
  for (const auto& c : paper_claims()) {
    if (std::find(seen.begin(), seen.end(), c.quote) != seen.end()) continue;
    seen.push_back(c.quote);
    o << "- line " << c.lines << ": \"" << c.quote << "\"\n";
  }
  o << "\n| paper lines | claim | scope | n | a | b | diff [95 % CI] | p | p (Holm) | verdict |\n"
    << "|---|---|---|---:|---:|---:|---|---:|---:|---|\n";
  for (const auto& r : results) {
    o << "| " << r.claim.lines << " | " << r.claim.id;
    if (r.claim.relation == Relation::kEquivalent) o << " (margin " << r.claim.margin << ")";
    o << " | " << r.scope << " | " << r.n << " | ";
    if (r.n == 0) {
      o << "| | | | | " << r.verdict << " |\n";
      continue;
    }
    o << std::fixed << std::setprecision(3) << r.mean_a << " | " << r.mean_b << " | " << r.diff
      << " [" << r.ci_lo << ", " << r.ci_hi << "] | " << std::defaultfloat << std::setprecision(2)
      << r.p << " | " << r.p_adjusted << " | " << r.verdict << " |\n";
  }
  return o.str();
}

}  // namespace cubedagger::study
