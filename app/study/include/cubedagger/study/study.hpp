#pragma once
// The simulation study: which runs a sweep consists of (conditions x seeds x tasks, plus the
// expert and zero-action baselines of every task), where each one lives on disk, and the
// aggregation of finished runs into Retention and Robustness normalised by the expert.
//
// Directory layout of a study DIR (several machines' DIRs merge by copying them together):
//   DIR/study.json                            the plan the sweep was started with
//   DIR/runs/<task>/<method>/seed-<s>/         one `cubedagger run` (metrics.csv, eval.csv,
//                                               policy.cdp, run.json, DONE)
//   DIR/baselines/<task>/{expert,zero}/        one `cubedagger eval` each (eval.csv, DONE)
//   DIR/logs/                                  one log per run
//   DIR/summary.csv, DIR/runs.csv               written by `sweep` and by `report`

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::options {
class ArgParser;
}

namespace cubedagger::study {

/// Declare the options that select a departure (--deploy, --gate-norm, --multiplier-lr-scale,
/// --disturbance); `training` false leaves out the ones only training uses.
void add_departure_options(options::ArgParser& p, bool training);
/// Read them back (UsageError naming the option for a bad value).
Departures departures_from(const options::ArgParser& p, bool training);

struct SweepPlan {
  std::string preset;  ///< "quick", "full" or "custom"
  std::vector<std::string> tasks;
  std::vector<std::string> methods;
  std::vector<std::uint64_t> seeds;
  int episodes = 20;
  int max_steps = 0;
  int eval_episodes = 5;
  int baseline_episodes = 10;
  Departures departures;  ///< passed to every run (and the disturbance to the baselines)
};

/// Where a result came from: the build (commit, compiler, flags, the SIMD instruction sets the
/// learning engine's kernels were compiled for, as Eigen reports them inside the core library the
/// process loaded) and the CPU it ran on (model and SIMD features from /proc/cpuinfo). Same build
/// + same core level + same CPU features = the same numbers.
struct BuildFingerprint {
  std::string commit;        ///< source commit, "+changes" when the tree had uncommitted edits
  std::string compiler;      ///< e.g. "GNU 12.2.0"
  std::string flags;         ///< build type and compiler flags
  std::string simd;          ///< the loaded core's Eigen::SimdInstructionSetsInUse()
  std::string core_library;  ///< the file the core was loaded from (which x86-64 level)
  std::string cpu_model;
  std::string cpu_simd;  ///< the CPU's SIMD-related feature flags, sorted
};
BuildFingerprint this_build();
/// As flat JSON (one member per line; `command` added when not empty).
std::string fingerprint_json(const BuildFingerprint& f, const std::string& command = "");

/// The paper's five conditions, in the order of its figures.
std::vector<std::string> paper_conditions();

/// "quick": five conditions, pusher/halfcheetah-headstand/hexaant, 3 seeds, 20 episodes per run,
/// 5 evaluation episodes per variant; "full": the same with 21 seeds, 50 episodes, 10 evaluation
/// episodes. Both use the tasks' full episode lengths. Throws UsageError for other names.
SweepPlan preset_plan(const std::string& name);

/// One child process of a sweep.
struct Job {
  std::string label;  ///< e.g. "pusher/C3/seed-2"
  std::filesystem::path out;
  std::filesystem::path log;
  std::vector<std::string> args;  ///< sub-command and its arguments (without the executable)
};

/// Baselines first (they are short), then runs ordered seed-major so that a partial study covers
/// every condition.
std::vector<Job> plan_jobs(const SweepPlan& plan, const std::filesystem::path& dir);

std::string plan_to_json(const SweepPlan& plan);
/// Write DIR/study.json; refuse (std::runtime_error) when DIR already holds a study with another
/// plan (episodes, steps or evaluation length differ), since their runs would not be comparable.
void write_or_check_plan(const SweepPlan& plan, const std::filesystem::path& dir);

/// A shell-quoted command line.
std::string shell_command(const std::string& exe, const std::vector<std::string>& args);
/// The path of the running executable ("cubedagger" when /proc/self/exe cannot be read).
std::string self_exe();
/// Provenance of a study directory: DIR/build.json holds this build's fingerprint and the exact
/// command (`args`, after the executable) of the latest invocation; DIR/`log_name` keeps one line
/// per invocation (a study resumed by another build shows it there).
void record_provenance(const std::filesystem::path& dir, const std::vector<std::string>& args,
                       const std::string& log_name);

// --- Aggregation -----------------------------------------------------------------------------

struct Baseline {
  bool present = false;
  double expert_clean_mean = 0, expert_clean_min = 0;
  double expert_disturbed_mean = 0, expert_disturbed_min = 0;
  double zero_clean_mean = 0, zero_disturbed_mean = 0;
};

/// The agent "acts" in an episode once its mean share of a^c reaches this: below it the executed
/// action is the expert's to within 0.1 % of its weight (the consensus never gives exactly 0).
inline constexpr double kAgentActsShare = 1e-3;

struct RunData {
  std::string task, method;
  std::uint64_t seed = 0;
  std::vector<double> score, diff, expert_share;  ///< per training episode
  double retention_raw = 0;                       ///< mean training score
  double robustness_raw = 0;                      ///< mean disturbed evaluation score
  double clean_raw = 0;                           ///< mean clean evaluation score
  double retention = 0, robustness = 0;           ///< normalised (NaN without a baseline)
  /// The trained policy alone, undisturbed, normalised by the clean baselines.
  double clean = 0;
  /// Episodes before the agent first acts: its share of a^c stays below kAgentActsShare (all
  /// episodes for behaviour cloning).
  int warmup_episodes = 0;
  double expert_share_mean = 0;  ///< mean over the episodes of the expert's share of a^c
  /// The trained policy alone, undisturbed: mean over steps of mean_i |a_i - a^expert_i| on the
  /// states it visits (eval.csv's expert_diff; NaN when eval.csv has none).
  double imitation_error = 0;
  /// What the disturbance costs the trained policy: (clean_raw - robustness_raw) over the clean
  /// baselines' range (expert - zero action), so robustness and clean differ by it up to their
  /// two normalisations.
  double disturbance_cost = 0;
  /// The sampling variance of `robustness` from its evaluation episodes alone: the normalised
  /// disturbed scores' variance over their number (what more evaluation episodes would shrink).
  double robustness_sampling_var = 0;
  /// Mean score of the episodes from the first one in which the agent acted, raw and normalised
  /// (NaN when the agent never acted).
  double retention_after_warmup_raw = 0, retention_after_warmup = 0;
  double diff_mean = 0;  ///< mean over episodes of Diff
  double diff_late = 0;  ///< mean Diff over the second half of the episodes
  double steps_per_s = 0;
  double wall_s = 0;
};

struct StudyData {
  std::vector<std::string> tasks;    ///< in plan order (or sorted when no plan)
  std::vector<std::string> methods;  ///< paper conditions first, then the others
  std::map<std::string, Baseline> baselines;
  std::vector<RunData> runs;
};

/// Normalise a score: 0 = the zero-action policy, 1 = the expert: (x - zero) / (expert - zero).
double normalise(double x, double zero, double expert);

/// Read every finished run and baseline under `dir`. Throws std::runtime_error naming the file
/// when a finished run's files are malformed, and when there is no finished run at all.
StudyData load_study(const std::filesystem::path& dir);

struct Stat {
  int n = 0;
  double mean = 0, std = 0, min = 0, max = 0;
};
Stat stat_of(const std::vector<double>& v);  ///< sample std (n - 1); NaNs are skipped

/// Per (task, method) and pooled over tasks ("all"): n, retention/robustness mean and std.
Table summary_table(const StudyData& data);
/// One row per run: raw and normalised values.
Table runs_table(const StudyData& data);
/// The summary as a Markdown table (for docs/results.md).
std::string summary_markdown(const StudyData& data);

}  // namespace cubedagger::study
