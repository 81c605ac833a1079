// `cubedagger report DIR`: the paper's two figures (PNG and SVG) and the summary tables.

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/study/departure.hpp"
#include "cubedagger/study/report.hpp"
#include "cubedagger/study/study.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

namespace fs = std::filesystem;

int cmd_report(const Args& args) {
  return guarded("report", [&] {
    ArgParser p("report",
                "Figures of a study directory (from `cubedagger sweep`, or several merged):\n"
                "  learning.{png,svg}   Diff and Score against episode per condition (mean over\n"
                "                       seeds, shaded +-1 std clipped to the seeds' range), the\n"
                "                       expert's average dashed;\n"
                "  evaluation.{png,svg} Retention and Robustness per condition (normalised: 0 =\n"
                "                       zero action, 1 = expert), the expert's worst case dashed.\n"
                "Also writes DIR/summary.csv, DIR/runs.csv, DIR/summary.md, and DIR/claims.csv\n"
                "and DIR/claims.md: every ordering the paper's text states, per task and pooled,\n"
                "with the paired difference over seeds, its bootstrap 95 % interval, a Wilcoxon\n"
                "signed-rank p-value (Holm-corrected) and the verdict, and DIR/claims-causes.csv\n"
                "and .md: for every claim row not reproduced, the measured quantities that can\n"
                "explain it (the expert's share, the warm-up, Diff; the undisturbed score, what\n"
                "the disturbance costs, the imitation error) and the seeds a test would need.");
    p.positional("DIR", "study directory")
        .option("figures", "DIR", "where the figures go (default: DIR/figures)")
        .option("against", "BASE",
                "a study with the paper's settings that DIR departs from (same seeds): also "
                "writes DIR/departure.md and DIR/departure.csv, every shared condition, task "
                "and metric as DIR - BASE with its interval and Holm-corrected p");
    if (!p.parse(args)) return 0;
    const fs::path dir = p.get("DIR");
    const fs::path figures = p.given("figures") ? fs::path(p.get("figures")) : dir / "figures";
    const StudyData data = load_study(dir);
    for (const auto& t : data.tasks) {
      if (!data.baselines.count(t)) {
        std::fprintf(stderr,
                     "warning: no finished baselines for task %s: its normalised values are "
                     "missing (run the sweep again to compute them)\n",
                     t.c_str());
      }
    }
    auto files = write_report(data, dir, figures);
    if (p.given("against")) {
      const fs::path base_dir = p.get("against");
      const StudyData base = load_study(base_dir);
      const auto effects = compare_studies(data, base);
      if (effects.empty())
        throw std::runtime_error(dir.string() + " and " + base_dir.string() +
                                 " share no condition, task and seed: nothing to compare");
      write_text_atomic(dir / "departure.csv", departure_table(effects).to_csv());
      write_text_atomic(dir / "departure.md", departure_markdown(effects, base_dir.string()));
      files.push_back(dir / "departure.csv");
      files.push_back(dir / "departure.md");
    }
    std::cout << summary_markdown(data) << "\n" << read_text(dir / "claims.md");
    for (const auto& f : files) std::fprintf(stderr, "wrote %s\n", f.string().c_str());
    return 0;
  });
}

int cmd_build_info(const Args& args) {
  return guarded("build-info", [&] {
    ArgParser p("build-info",
                "Print this build's fingerprint as JSON: source commit, compiler, build flags,\n"
                "the SIMD instruction sets its kernels were compiled for (as Eigen reports\n"
                "them), and this CPU's model and SIMD features. A study directory keeps the\n"
                "sweep's in build.json; the same build on a CPU with the same features\n"
                "reproduces a headless study exactly (scripts/reproduce-quick-study.sh).");
    if (!p.parse(args)) return 0;
    std::cout << fingerprint_json(this_build());
    return 0;
  });
}

}  // namespace cubedagger::cli
