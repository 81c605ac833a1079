#include "cubedagger/study/departure.hpp"

#include <algorithm>
#include <iomanip>
#include <sstream>

#include "cubedagger/random.hpp"

namespace cubedagger::study {

std::vector<std::string> departure_metrics() {
  return {"retention", "retention_after_warmup", "robustness", "clean", "diff", "expert_share"};
}

std::vector<DepartureEffect> compare_studies(const StudyData& departure, const StudyData& base) {
  std::vector<std::string> tasks;
  for (const auto& t : departure.tasks) {
    if (std::find(base.tasks.begin(), base.tasks.end(), t) != base.tasks.end()) tasks.push_back(t);
  }
  std::vector<std::string> methods;
  for (const auto& m : departure.methods) {
    if (std::find(base.methods.begin(), base.methods.end(), m) != base.methods.end())
      methods.push_back(m);
  }
  std::vector<std::string> scopes = tasks;
  if (tasks.size() > 1) scopes.push_back("all");
  std::vector<DepartureEffect> out;
  std::uint64_t row_seed = 0;
  for (const auto& method : methods) {
    for (const auto& metric : departure_metrics()) {
      for (const auto& scope : scopes) {
        std::vector<double> a, b;
        pair_up(seed_values(departure, metric, method, scope, tasks),
                seed_values(base, metric, method, scope, tasks), a, b);
        ++row_seed;
        if (a.empty()) continue;
        const PairedSummary pr = summarize_pairs(a, b, Rng::derive(0x6465706172ULL, row_seed));
        DepartureEffect e;
        e.scope = scope;
        e.method = method;
        e.metric = metric;
        e.n = pr.n;
        e.base_mean = pr.mean_b;
        e.departure_mean = pr.mean_a;
        e.diff = pr.diff;
        e.ci_lo = pr.ci_lo;
        e.ci_hi = pr.ci_hi;
        e.p_two_sided = pr.p_two_sided;
        out.push_back(e);
      }
    }
  }
  std::vector<double> ps;
  for (const auto& e : out) ps.push_back(e.p_two_sided);
  const std::vector<double> adjusted = holm_adjust(ps);
  for (std::size_t i = 0; i < out.size(); ++i) out[i].p_adjusted = adjusted[i];
  return out;
}

Table departure_table(const std::vector<DepartureEffect>& effects) {
  Table t({"scope", "method", "metric", "n", "paper_setting", "departure", "diff", "ci95_lo",
           "ci95_hi", "p_two_sided", "p_holm"});
  for (const auto& e : effects) {
    t.add_row({e.scope, e.method, e.metric, std::to_string(e.n), fmt(e.base_mean),
               fmt(e.departure_mean), fmt(e.diff), fmt(e.ci_lo), fmt(e.ci_hi), fmt(e.p_two_sided),
               fmt(e.p_adjusted)});
  }
  return t;
}

std::string departure_markdown(const std::vector<DepartureEffect>& effects,
                               const std::string& base_label, double alpha) {
  std::ostringstream o;
  o << "This study against " << base_label
    << " (the paper's settings), paired by seed: diff = departure - paper's setting, its 95 % "
       "percentile bootstrap interval ("
    << kBootstrapResamples << " resamples), a two-sided Wilcoxon signed-rank p and Holm over all "
    << effects.size() << " rows (family-wise alpha " << alpha
    << "); 'changed' when the adjusted p is below alpha.\n\n"
    << "| scope | condition | metric | n | paper's setting | departure | diff [95 % CI] | p | "
       "p (Holm) | |\n"
    << "|---|---|---|---:|---:|---:|---|---:|---:|---|\n";
  for (const auto& e : effects) {
    o << "| " << e.scope << " | " << e.method << " | " << e.metric << " | " << e.n << " | "
      << std::fixed << std::setprecision(3) << e.base_mean << " | " << e.departure_mean << " | "
      << e.diff << " [" << e.ci_lo << ", " << e.ci_hi << "] | " << std::defaultfloat
      << std::setprecision(2) << e.p_two_sided << " | " << e.p_adjusted << " | "
      << (e.p_adjusted < alpha ? "changed" : "") << " |\n";
  }
  return o.str();
}

}  // namespace cubedagger::study
