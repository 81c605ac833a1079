#pragma once
// The paper's two figures from a study directory: learning curves (Diff and Score against
// episode per condition, the expert's average dashed) and the statistical evaluation (Retention
// and Robustness per condition, the expert's worst case dashed).

#include <filesystem>
#include <string>
#include <vector>

#include "cubedagger/study/plot.hpp"
#include "cubedagger/study/study.hpp"

namespace cubedagger::study {

plot::Figure learning_figure(const StudyData& data);
plot::Figure evaluation_figure(const StudyData& data);

/// Write learning.{png,svg}, evaluation.{png,svg} into `figures_dir` and summary.csv, runs.csv,
/// summary.md into `study_dir`. Returns the files written.
std::vector<std::filesystem::path> write_report(const StudyData& data,
                                                const std::filesystem::path& study_dir,
                                                const std::filesystem::path& figures_dir);

}  // namespace cubedagger::study
