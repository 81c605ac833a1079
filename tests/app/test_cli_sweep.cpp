// A tiny study on the pendulum through real child processes: resumability (a finished run is
// skipped, a missing one redone), failures leave finished runs intact, --emit-jobs, and the
// report's PNG and SVG files.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "commands.hpp"
#include "cubedagger/core_info.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call
namespace {

namespace fs = std::filesystem;

class CliSweep : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("cubedagger-sweep-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static Args sweep_args(const std::string& exe = CUBEDAGGER_CLI_EXE) {
    return {"--out",
            dir_.string(),
            "--tasks",
            "pendulum",
            "--methods",
            "EV2,C3",
            "--seeds",
            "2",
            "--episodes",
            "2",
            "--max-steps",
            "40",
            "--eval-episodes",
            "1",
            "--baseline-episodes",
            "2",
            "--jobs",
            "2",
            "--exe",
            exe,
            "--quiet"};
  }
  int call(int (*fn)(const Args&), const Args& args) {
    testing::internal::CaptureStderr();
    testing::internal::CaptureStdout();
    const int rc = fn(args);
    err_ = testing::internal::GetCapturedStderr();
    out_ = testing::internal::GetCapturedStdout();
    return rc;
  }
  static fs::path run_dir(const std::string& method, int seed) {
    return dir_ / "runs" / "pendulum" / method / ("seed-" + std::to_string(seed));
  }

  static fs::path dir_;
  std::string err_, out_;
};
fs::path CliSweep::dir_;

TEST_F(CliSweep, RunsEverythingThenResumesOnlyWhatIsMissing) {
  ASSERT_EQ(call(cmd_sweep, sweep_args()), 0) << err_;
  for (const char* m : {"EV2", "C3"}) {
    for (int s = 0; s < 2; ++s) EXPECT_TRUE(run_is_done(run_dir(m, s))) << m << s;
  }
  EXPECT_TRUE(run_is_done(dir_ / "baselines" / "pendulum" / "expert"));
  EXPECT_TRUE(run_is_done(dir_ / "baselines" / "pendulum" / "zero"));
  const Table summary = Table::read(dir_ / "summary.csv", {"retention_mean", "robustness_mean"});
  EXPECT_EQ(summary.rows(), 2u);  // one task, two conditions

  // Mark a finished run, delete another, leave a stale temporary folder of a killed run.
  std::ofstream(run_dir("EV2", 0) / "sentinel") << "must survive";
  const std::string metrics_before = read_text(run_dir("EV2", 0) / "metrics.csv");
  fs::remove_all(run_dir("C3", 1));
  fs::create_directories(dir_ / "runs" / "pendulum" / "C3" / "seed-1.tmp-99999");

  // --emit-jobs lists exactly the missing run.
  ASSERT_EQ(call(cmd_sweep,
                 [] {
                   auto a = sweep_args();
                   a.push_back("--emit-jobs");
                   a.push_back("-");
                   return a;
                 }()),
            0)
      << err_;
  std::istringstream lines(out_);
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    ++count;
    EXPECT_NE(line.find("--method C3"), std::string::npos) << line;
    EXPECT_NE(line.find("seed-1"), std::string::npos) << line;
  }
  EXPECT_EQ(count, 1);

  // A sweep whose runs all fail (the executable is /bin/false) leaves finished runs intact.
  EXPECT_EQ(call(cmd_sweep, sweep_args("/bin/false")), 1);
  EXPECT_NE(err_.find("1 of 1 runs failed"), std::string::npos) << err_;
  EXPECT_TRUE(fs::exists(run_dir("EV2", 0) / "sentinel"));
  EXPECT_FALSE(fs::exists(run_dir("C3", 1)));

  // The real resume redoes the missing run only.
  ASSERT_EQ(call(cmd_sweep, sweep_args()), 0) << err_;
  EXPECT_NE(err_.find("5 already finished"), std::string::npos) << err_;  // 2 baselines + 3 runs
  EXPECT_TRUE(run_is_done(run_dir("C3", 1)));
  EXPECT_TRUE(fs::exists(run_dir("EV2", 0) / "sentinel"));
  EXPECT_EQ(read_text(run_dir("EV2", 0) / "metrics.csv"), metrics_before);
  EXPECT_FALSE(fs::exists(dir_ / "runs" / "pendulum" / "C3" / "seed-1.tmp-99999"));
}

// build.json names the instruction sets of the core library the process loaded (the package
// carries one per x86-64 level), not those this program was compiled for.
TEST_F(CliSweep, BuildJsonNamesTheLoadedCoresInstructionSets) {
  ASSERT_EQ(call(cmd_sweep, sweep_args()), 0) << err_;
  const std::string build = read_text(dir_ / "build.json");
  EXPECT_NE(build.find("\"simd\": \"" + core_simd_instruction_sets() + "\""), std::string::npos)
      << build;
  EXPECT_NE(core_library_path().find("libcubedagger_core.so"), std::string::npos)
      << core_library_path();
  EXPECT_NE(build.find("\"core_library\""), std::string::npos) << build;
  EXPECT_NE(read_text(dir_ / "sweeps.log").find("simd=\"" + core_simd_instruction_sets()),
            std::string::npos);
}

TEST_F(CliSweep, ChangedPlanInTheSameDirectoryIsRefused) {
  auto args = sweep_args();
  args.push_back("--eval-episodes");
  args.push_back("3");
  EXPECT_EQ(call(cmd_sweep, args), 1);
  EXPECT_NE(err_.find("not be comparable"), std::string::npos) << err_;
}

TEST_F(CliSweep, ReportWritesValidPngAndSvg) {
  ASSERT_EQ(call(cmd_report, {dir_.string()}), 0) << err_;
  for (const char* name : {"learning", "evaluation"}) {
    SCOPED_TRACE(name);
    const fs::path png = dir_ / "figures" / (std::string(name) + ".png");
    const std::string bytes = read_text(png);
    ASSERT_GT(bytes.size(), 8u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty());
    EXPECT_GT(img.cols, 800);
    EXPECT_GT(img.rows, 300);
    // Something was drawn: the image is not one flat colour.
    double lo = 0, hi = 0;
    cv::minMaxLoc(img.reshape(1), &lo, &hi);
    EXPECT_LT(lo, 80);
    EXPECT_EQ(hi, 255);

    const std::string svg = read_text(dir_ / "figures" / (std::string(name) + ".svg"));
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
    EXPECT_NE(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
    EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
    EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos);  // the expert's dashed line
    // Text is drawn as the font's glyph outlines (the same as on the PNG), defined once each.
    EXPECT_NE(svg.find("<symbol overflow=\"visible\" id=\"glyph0-1\">"), std::string::npos);
    EXPECT_NE(svg.find("<use xlink:href=\"#glyph0-1\""), std::string::npos);
  }
  const std::string md = read_text(dir_ / "summary.md");
  EXPECT_NE(md.find("| pendulum | EV2 | 2 |"), std::string::npos) << md;
  EXPECT_TRUE(fs::exists(dir_ / "claims-causes.md"));
  EXPECT_TRUE(fs::exists(dir_ / "claims-causes.csv"));
  // A study against itself: every condition and metric paired, no difference anywhere.
  ASSERT_EQ(call(cmd_report, {dir_.string(), "--against", dir_.string()}), 0) << err_;
  const Table dep = Table::read(dir_ / "departure.csv", {"method", "metric", "n", "diff"});
  EXPECT_GT(dep.rows(), 0u);
  for (std::size_t r = 0; r < dep.rows(); ++r) {
    EXPECT_EQ(dep.number(r, "n"), 2);
    EXPECT_EQ(dep.number(r, "diff"), 0.0) << dep.cell(r, "method") << " " << dep.cell(r, "metric");
  }
  fs::remove(dir_ / "departure.csv");
  fs::remove(dir_ / "departure.md");
}

// scripts/reevaluate-study.sh: the selected policies evaluated again with other options (in
// parallel), the others copied; a second call does nothing; a policy that cannot be evaluated
// leaves no DONE, and the script names it and fails.
TEST_F(CliSweep, ReevaluateStudyRedoesOnlyTheSelectedPoliciesAndNamesAFailure) {
  const std::string script =
      std::string(CUBEDAGGER_TEST_DIR) + "/../../scripts/reevaluate-study.sh";
  const fs::path dst = dir_.string() + "-re";
  fs::remove_all(dst);
  const std::string cmd = script + " --exe " + CUBEDAGGER_CLI_EXE +
                          " --methods C3 --eval-episodes 2 --jobs 2 " + dir_.string() + " " +
                          dst.string() + " -- --disturbance add > " + dst.string() + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dst.string() + ".log");
  for (int seed = 0; seed < 2; ++seed) {
    const auto rel = run_dir("C3", seed).lexically_relative(dir_);
    EXPECT_EQ(Table::read(dst / rel / "eval.csv", {"disturbed"}).rows(), 4u);
    const auto ev2 = run_dir("EV2", seed).lexically_relative(dir_);
    EXPECT_EQ(read_text(dst / ev2 / "eval.csv"), read_text(run_dir("EV2", seed) / "eval.csv"));
  }
  EXPECT_NE(read_text(dst / "reevaluation.txt").find("--disturbance add"), std::string::npos);
  const auto stamp = fs::last_write_time(dst / "runs" / "pendulum" / "C3" / "seed-0" / "eval.csv");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dst.string() + ".log");
  EXPECT_EQ(fs::last_write_time(dst / "runs" / "pendulum" / "C3" / "seed-0" / "eval.csv"), stamp);

  // A damaged policy: its evaluation fails, the others finish.
  const fs::path src = dir_.string() + "-damaged";
  fs::remove_all(src);
  fs::copy(dir_, src, fs::copy_options::recursive);
  std::ofstream(src / "runs" / "pendulum" / "C3" / "seed-1" / "policy.cdp") << "not a policy";
  const fs::path dst2 = dir_.string() + "-re2";
  fs::remove_all(dst2);
  const std::string bad = script + " --exe " + CUBEDAGGER_CLI_EXE + " --methods C3 " +
                          src.string() + " " + dst2.string() + " -- > " + dst2.string() +
                          ".log 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  const std::string log = read_text(dst2.string() + ".log");
  EXPECT_NE(log.find("runs/pendulum/C3/seed-1/ failed"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(dst2 / "runs" / "pendulum" / "C3" / "seed-0" / "DONE"));
  EXPECT_FALSE(fs::exists(dst2 / "runs" / "pendulum" / "C3" / "seed-1" / "DONE"));
  for (const fs::path& p : {dst, src, dst2}) {
    fs::remove_all(p);
    fs::remove(p.string() + ".log");
  }
}

TEST_F(CliSweep, ReportErrorsNameTheProblem) {
  const fs::path empty = dir_.string() + "-empty";
  fs::create_directories(empty);
  EXPECT_EQ(call(cmd_report, {empty.string()}), 1);
  EXPECT_NE(err_.find("no finished run"), std::string::npos) << err_;
  EXPECT_EQ(call(cmd_report, {(dir_.string() + "-nowhere")}), 1);
  EXPECT_NE(err_.find("no such directory"), std::string::npos) << err_;
  // A finished run with a damaged metrics file.
  const fs::path run = empty / "runs" / "pendulum" / "C3" / "seed-0";
  fs::create_directories(run);
  std::ofstream(run / "DONE") << "finished\n";
  std::ofstream(run / "metrics.csv") << "episode,score\n0,1,2\n";
  EXPECT_EQ(call(cmd_report, {empty.string()}), 1);
  EXPECT_NE(err_.find("metrics.csv"), std::string::npos) << err_;
  EXPECT_EQ(call(cmd_report, {dir_.string(), "--against", dir_.string() + "-nowhere"}), 1);
  EXPECT_NE(err_.find("-nowhere: no such directory"), std::string::npos) << err_;
  EXPECT_EQ(call(cmd_report, {}), 2);
  fs::remove_all(empty);
}

}  // namespace
}  // namespace cubedagger::cli
