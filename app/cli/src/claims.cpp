#include "cubedagger/cli/claims.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include "cubedagger/random.hpp"

namespace cubedagger::cli {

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

double metric_of(const RunData& r, const std::string& metric) {
  if (metric == "retention") return r.retention;
  if (metric == "retention_after_warmup") return r.retention_after_warmup;
  if (metric == "robustness") return r.robustness;
  if (metric == "clean") return r.clean;
  if (metric == "diff") return r.diff_mean;
  if (metric == "diff_late") return r.diff_late;
  return kNaN;
}

// Standard normal upper tail.
double normal_sf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

}  // namespace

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

std::vector<ClaimResult> evaluate_claims(const StudyData& data, double alpha) {
  // value[metric][method][task][seed]
  std::map<std::string, std::map<std::uint64_t, double>> by_key;
  auto key = [](const std::string& method, const std::string& task) { return method + "|" + task; };
  std::vector<ClaimResult> out;
  std::vector<std::string> scopes = data.tasks;
  if (data.tasks.size() > 1) scopes.push_back("all");
  std::uint64_t row_seed = 0;
  for (const Claim& claim : paper_claims()) {
    by_key.clear();
    for (const auto& r : data.runs) {
      if (r.method != claim.a && r.method != claim.b) continue;
      by_key[key(r.method, r.task)][r.seed] = metric_of(r, claim.metric);
    }
    for (const auto& scope : scopes) {
      ClaimResult res;
      res.claim = claim;
      res.scope = scope;
      std::vector<double> va, vb;
      auto value = [&](const std::string& method, std::uint64_t seed) {
        if (scope != "all") {
          auto it = by_key.find(key(method, scope));
          if (it == by_key.end()) return kNaN;
          auto jt = it->second.find(seed);
          return jt == it->second.end() ? kNaN : jt->second;
        }
        double s = 0;
        for (const auto& t : data.tasks) {
          auto it = by_key.find(key(method, t));
          if (it == by_key.end()) return kNaN;
          auto jt = it->second.find(seed);
          if (jt == it->second.end() || !std::isfinite(jt->second)) return kNaN;
          s += jt->second;
        }
        return s / double(data.tasks.size());
      };
      std::map<std::uint64_t, bool> seeds;
      for (const auto& [k, m] : by_key) {
        for (const auto& [seed, v] : m) seeds[seed] = true;
      }
      for (const auto& [seed, unused] : seeds) {
        const double a = value(claim.a, seed), b = value(claim.b, seed);
        if (std::isfinite(a) && std::isfinite(b)) {
          va.push_back(a);
          vb.push_back(b);
        }
      }
      res.n = static_cast<int>(va.size());
      ++row_seed;
      if (res.n == 0) {
        res.mean_a = res.mean_b = res.diff = res.ci_lo = res.ci_hi = kNaN;
        res.verdict = "no data";
        out.push_back(res);
        continue;
      }
      std::vector<double> d(va.size());
      for (std::size_t i = 0; i < d.size(); ++i) d[i] = va[i] - vb[i];
      res.mean_a = stat_of(va).mean;
      res.mean_b = stat_of(vb).mean;
      res.diff = stat_of(d).mean;
      bootstrap_mean_ci(d, 0.95, kBootstrapResamples, Rng::derive(0x636c61696dULL, row_seed),
                        res.ci_lo, res.ci_hi);
      res.p_two_sided = wilcoxon_signed_rank_p(d, 0);
      if (claim.relation == Relation::kEquivalent) {
        std::vector<double> up(d), down(d);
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
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i].verdict != "no data") idx.push_back(i);
  }
  std::sort(idx.begin(), idx.end(),
            [&](std::size_t a, std::size_t b) { return out[a].p < out[b].p; });
  const double m = static_cast<double>(idx.size());
  double running = 0;
  for (std::size_t r = 0; r < idx.size(); ++r) {
    running = std::max(running, std::min(1.0, (m - double(r)) * out[idx[r]].p));
    out[idx[r]].p_adjusted = running;
  }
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

}  // namespace cubedagger::cli
