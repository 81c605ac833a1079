#pragma once
// A departure from the paper's settings, measured: a study run with the departure against the
// study with the paper's settings, paired by seed (the same initial states and policy seeds),
// for every condition, task and metric both have.

#include <string>
#include <vector>

#include "cubedagger/study/claims.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {

/// One condition and metric of a departure study against the study with the paper's settings,
/// paired by seed (the same initial states and policy seeds).
struct DepartureEffect {
  std::string scope;  ///< a task, or "all" (each seed's mean over the tasks)
  std::string method, metric;
  int n = 0;
  double base_mean = 0, departure_mean = 0, diff = 0, ci_lo = 0, ci_hi = 0;
  double p_two_sided = 1;  ///< Wilcoxon signed-rank
  double p_adjusted = 1;   ///< Holm over every row of the comparison
};

/// The metrics a departure is measured on.
std::vector<std::string> departure_metrics();

/// Every condition, task and metric that both studies have: departure - base.
std::vector<DepartureEffect> compare_studies(const StudyData& departure, const StudyData& base);
Table departure_table(const std::vector<DepartureEffect>& effects);
std::string departure_markdown(const std::vector<DepartureEffect>& effects,
                               const std::string& base_label, double alpha = kClaimsAlpha);

}  // namespace cubedagger::study
