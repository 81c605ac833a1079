// `cubedagger sweep`: conditions x seeds x tasks as separate `cubedagger run` processes, at most
// --jobs at a time, resumable (a run whose DONE marker exists is not redone).

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/study/job_runner.hpp"
#include "cubedagger/study/progress.hpp"
#include "cubedagger/study/report.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/study.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

namespace fs = std::filesystem;

namespace {

// The last non-empty line of a log (the child's error message).
std::string last_line(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \r\t") != std::string::npos) last = line;
  }
  return last;
}

// Temporary folders left by runs that were killed (they never got renamed into place).
void remove_stale_temporaries(const fs::path& root) {
  if (!fs::is_directory(root)) return;
  std::vector<fs::path> stale;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator();
       ++it) {
    if (it->is_directory() && it->path().filename().string().find(".tmp-") != std::string::npos) {
      stale.push_back(it->path());
      it.disable_recursion_pending();
    }
  }
  for (const auto& p : stale) fs::remove_all(p);
}

void declare_options(ArgParser& p) {
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  p.option("out", "DIR", "study directory", "", true)
      .option("preset", "NAME", "quick or full (see below)", "quick")
      .option("tasks", "LIST", "comma-separated tasks (overrides the preset)")
      .option("methods", "LIST", "comma-separated methods (overrides the preset)")
      .option("seeds", "N", "seeds 0..N-1 (overrides the preset)")
      .option("episodes", "N", "data-collection episodes per run (overrides the preset)")
      .option("max-steps", "N", "cap on steps per episode, 0 = task length (overrides)")
      .option("eval-episodes", "N", "evaluation episodes per variant (overrides the preset)")
      .option("baseline-episodes", "N", "expert / zero baseline episodes (overrides)")
      .option("jobs", "N", "processes at once", std::to_string(cores))
      .option("exe", "PATH", "cubedagger executable to run (default: this one)")
      .option("emit-jobs", "FILE",
              "write one shell command per unfinished run to FILE ('-' = stdout) instead of\n"
              "      running them (for GNU parallel over ssh, a Slurm array, ...)")
      .flag("quiet", "no progress bar");
  add_departure_options(p, /*training=*/true);
  p.epilog(
      "Presets (tasks pusher, halfcheetah-headstand, hexaant; conditions EV1 EV2 C1 C2 C3;\n"
      "full episode lengths):\n"
      "  quick  3 seeds, 20 episodes per run, 5 + 5 evaluation episodes, 20 + 20 baseline\n"
      "  full   21 seeds, 50 episodes per run, 10 + 10 evaluation episodes, 42 + 42 "
      "baseline\n"
      "Layout: DIR/runs/<task>/<method>/seed-<s>/, DIR/baselines/<task>/{expert,zero}/,\n"
      "DIR/logs/. Results of several machines merge by copying their DIRs together.");
}

// One run as its own `cubedagger run` process: "" when it finished, otherwise why not (the
// last line of its log, or the signal that killed it).
std::string run_one(const std::string& exe, const Job& job) {
  ProcessExit x;
  try {
    x = run_process(exe, job.args, job.log);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string(e.what()) +
                             " (give the cubedagger executable with --exe)");
  }
  if (x.signal != 0) return "killed by signal " + std::to_string(x.signal);
  if (!x.ok() || !run_is_done(job.out)) {
    const std::string why = last_line(job.log);
    return why.empty() ? std::string("failed") : why;
  }
  return {};
}

// The plan: the preset's, with the options given on top (then named "<preset>+custom").
SweepPlan plan_from(const ArgParser& p) {
  SweepPlan plan = preset_plan(p.get("preset"));
  bool custom = false;
  if (p.given("tasks")) plan.tasks = p.get_list("tasks"), custom = true;
  if (p.given("methods")) plan.methods = p.get_list("methods"), custom = true;
  if (p.given("seeds")) {
    plan.seeds.clear();
    const auto n = p.get_int("seeds", 1, 100000);
    for (long long s = 0; s < n; ++s) plan.seeds.push_back(static_cast<std::uint64_t>(s));
    custom = true;
  }
  if (p.given("episodes"))
    plan.episodes = static_cast<int>(p.get_int("episodes", 1, 1000000)), custom = true;
  if (p.given("max-steps"))
    plan.max_steps = static_cast<int>(p.get_int("max-steps", 0, 100000000)), custom = true;
  if (p.given("eval-episodes"))
    plan.eval_episodes = static_cast<int>(p.get_int("eval-episodes", 0, 100000)), custom = true;
  if (p.given("baseline-episodes"))
    plan.baseline_episodes = static_cast<int>(p.get_int("baseline-episodes", 1, 100000)),
    custom = true;
  plan.departures = departures_from(p, /*training=*/true);
  if (!plan.departures.is_default()) custom = true;
  if (custom) plan.preset = p.get("preset") + "+custom";
  try {
    for (const auto& t : plan.tasks) validate_task(t);
    for (const auto& m : plan.methods) validate_method(m);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return plan;
}

// One shell command per unfinished run, to FILE or standard output ('-'), instead of running
// them.
void emit_jobs(const std::string& target, const std::string& exe, const std::vector<Job>& pending,
               std::size_t skipped) {
  std::string text;
  for (const auto& j : pending) text += shell_command(exe, j.args) + "\n";
  if (target == "-") {
    std::cout << text;
  } else {
    write_text_atomic(target, text);
    std::fprintf(stderr, "wrote %zu commands to %s (%zu finished runs left out)\n", pending.size(),
                 target.c_str(), skipped);
  }
}

// Summaries of whatever has finished (finished runs stay valid even when others failed).
void write_summaries(const fs::path& dir) {
  try {
    const StudyData data = load_study(dir);
    write_text_atomic(dir / "summary.csv", summary_table(data).to_csv());
    write_text_atomic(dir / "runs.csv", runs_table(data).to_csv());
    write_text_atomic(dir / "summary.md", summary_markdown(data));
    std::cout << summary_markdown(data);
    std::fprintf(stderr, "wrote %s/summary.csv; figures: cubedagger report %s\n",
                 dir.string().c_str(), dir.string().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "no summary: %s\n", e.what());
  }
}

}  // namespace

int cmd_sweep(const Args& args) {
  return guarded("sweep", [&] {
    ArgParser p("sweep",
                "The simulation study: every condition x seed x task as its own `cubedagger run`\n"
                "process (at most --jobs at once), plus the expert and zero-action baselines of\n"
                "each task. Resumable: a run whose directory is finished is skipped, so the same\n"
                "command continues an interrupted study. Writes DIR/summary.csv (Retention and\n"
                "Robustness normalised by the expert, mean and std per condition and task) and\n"
                "DIR/runs.csv.");
    declare_options(p);
    if (!p.parse(args)) return 0;
    const SweepPlan plan = plan_from(p);
    const int jobs_at_once = static_cast<int>(p.get_int("jobs", 1, 4096));
    // Emitted commands keep --out as given (relative paths then resolve on each machine).
    const fs::path dir = p.given("emit-jobs") ? fs::path(p.get("out")) : fs::absolute(p.get("out"));
    const std::string exe = p.given("exe") ? p.get("exe") : self_exe();

    write_or_check_plan(plan, dir);
    const auto all = plan_jobs(plan, dir);
    std::vector<Job> pending;
    for (const auto& j : all) {
      if (!run_is_done(j.out)) pending.push_back(j);
    }
    const std::size_t skipped = all.size() - pending.size();

    if (p.given("emit-jobs")) {
      emit_jobs(p.get("emit-jobs"), exe, pending, skipped);
      return 0;
    }

    {
      // Provenance: the build and CPU of this sweep and its exact command. build.json holds the
      // latest; sweeps.log keeps one line per invocation (a study resumed by another build
      // shows it there, and every run.json names its own commit).
      std::vector<std::string> argv{"sweep"};
      argv.insert(argv.end(), args.begin(), args.end());
      record_provenance(dir, argv, "sweeps.log");
    }
    remove_stale_temporaries(dir / "runs");
    remove_stale_temporaries(dir / "baselines");
    std::fprintf(stderr, "study %s: %zu runs (%zu already finished), %d at a time\n",
                 dir.string().c_str(), all.size(), skipped, jobs_at_once);
    const auto t0 = std::chrono::steady_clock::now();
    ProgressBar bar("sweep", static_cast<long long>(pending.size()), !p.flag_set("quiet"));
    // One process per run, at most jobs_at_once at a time; a failed run leaves the others going.
    const auto failures = run_jobs(
        pending.size(), jobs_at_once, [&](std::size_t k) { return run_one(exe, pending[k]); },
        [&, finished = std::size_t(0), failed = std::size_t(0)](std::size_t k,
                                                                const std::string& why) mutable {
          ++finished;
          if (!why.empty()) ++failed;
          bar.update(static_cast<long long>(finished),
                     pending[k].label + (why.empty() ? "" : " FAILED") +
                         (failed == 0 ? "" : "  (" + std::to_string(failed) + " failed)"));
        });
    bar.finish();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "sweep wall time %s for %zu runs\n", format_duration(wall).c_str(),
                 pending.size());
    for (const auto& f : failures) {
      const Job& job = pending[f.index];
      std::fprintf(stderr, "FAILED %s: %s\n  log: %s\n", job.label.c_str(), f.why.c_str(),
                   job.log.string().c_str());
    }
    write_summaries(dir);
    if (!failures.empty()) {
      std::fprintf(stderr, "%zu of %zu runs failed; run the same command again to retry them\n",
                   failures.size(), pending.size());
      return 1;
    }
    return 0;
  });
}

}  // namespace cubedagger::cli
