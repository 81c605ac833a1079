// `cubedagger run`: one learning run of a method on a simulated task with its simulated expert.

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/rules.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "cubedagger/study/interrupt.hpp"
#include "cubedagger/study/progress.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/study.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

namespace fs = std::filesystem;

namespace {
std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

void declare_options(ArgParser& p) {
  p.option("task", "TASK",
           "simulated task (" + joined(sim::task_names()) + "); required unless --resume")
      .option("method", "METHOD",
              "method (" + joined(MethodConfig::names()) + "); required unless --resume")
      .option("out", "DIR", "output directory (must not exist unless --force)", "", true)
      .option("seed", "S", "seed of the policy, the noise and the initial states", "0")
      .option("episodes", "N", "data-collection episodes", "20")
      .option("max-steps", "N", "cap on steps per episode (0 = the task's episode length)", "0")
      .option("eval-episodes", "N", "evaluation episodes after training, per variant", "5")
      .option("hg-threshold", "X",
              "HG-DAgger's simulated human takes over when the agent's previous action "
              "differed from the expert's by more than X (max norm)",
              "0.3")
      .option("model", "FILE", "MJCF file replacing the task's model")
      .option("record", "FILE",
              "record every step of every training episode to the session file FILE "
              "(new, or one without episodes; see `cubedagger inspect`)")
      .option("resume", "FILE",
              "continue the session recorded in FILE: restore its dataset, policy and "
              "episode counter, run until --episodes episodes exist in all and record them "
              "into FILE; task, method and seed default to the session's")
      .flag("force", "replace DIR if it exists")
      .flag("quiet", "no progress bar");
  add_departure_options(p, /*training=*/true);
}

// What a resumed session fixes: its seed and the episodes it already holds.
struct Resumed {
  std::uint64_t seed = 0;
  std::int64_t episodes = 0;
};

// --resume FILE: the session's task, method, seed and engine choices, refusing options that
// contradict them.
Resumed resume_session(const ArgParser& p, RunOptions& o) {
  o.record_path = p.get("resume");
  o.resume = true;
  if (!fs::exists(o.record_path))
    throw UsageError("--resume " + o.record_path +
                     ": no such file (start a session with --record FILE)");
  const RecordedRun recorded = read_recorded_run(o.record_path);
  const std::string where = "--resume " + o.record_path + ": the session was recorded ";
  if (!p.given("task")) o.task = recorded.task;
  if (!p.given("method")) o.method = recorded.method;
  if (o.task != recorded.task)
    throw UsageError(where + "on task '" + recorded.task + "', not '" + o.task +
                     "' (omit --task to use the session's)");
  if (o.method != recorded.method)
    throw UsageError(where + "with method '" + recorded.method + "', not '" + o.method +
                     "' (omit --method to use the session's)");
  if (p.given("seed") &&
      static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62)) != recorded.seed)
    throw UsageError(where + "with seed " + std::to_string(recorded.seed) + ", not " +
                     p.get("seed") + " (omit --seed to use the session's)");
  // The resumed engine is the session's: its normalisation is recorded as it was.
  if (p.given("normalization") && o.departures.normalization != recorded.normalization)
    throw UsageError(where + "with --normalization " + to_string(recorded.normalization) +
                     ", not " + to_string(o.departures.normalization) +
                     " (omit --normalization to use the session's)");
  o.departures.normalization = recorded.normalization;
  o.departures.normalization_floor = recorded.normalization_floor;
  // So are its gate norms, multiplier rate and deployment; run.json records them as they are.
  if (p.given("gate-norm") && o.departures.gate_norm != recorded.gate_norm)
    throw UsageError(where + "with --gate-norm " + recorded.gate_norm + ", not " +
                     o.departures.gate_norm + " (omit --gate-norm to use the session's)");
  if (p.given("multiplier-lr-scale") &&
      o.departures.multiplier_lr_scale != recorded.multiplier_lr_scale)
    throw UsageError(where + "with --multiplier-lr-scale " +
                     std::to_string(recorded.multiplier_lr_scale) + ", not " +
                     p.get("multiplier-lr-scale") +
                     " (omit --multiplier-lr-scale to use the session's)");
  if (p.given("deploy") && o.departures.deployment != recorded.deployment)
    throw UsageError(
        where + "with --deploy " +
        (recorded.deployment.empty() ? std::string("the method's own") : recorded.deployment) +
        ", not " + o.departures.deployment + " (omit --deploy to use the session's)");
  o.departures.gate_norm = recorded.gate_norm;
  o.departures.multiplier_lr_scale = recorded.multiplier_lr_scale;
  o.departures.deployment = recorded.deployment;
  return {recorded.seed, recorded.next_episode};
}

// The run's options from the command line (and the session, with --resume); throws UsageError.
RunOptions run_options(const ArgParser& p) {
  RunOptions o;
  o.departures = departures_from(p, /*training=*/true);
  o.task = p.get("task");
  o.method = p.get("method");
  if (p.given("record") && p.given("resume"))
    throw UsageError("give either --record FILE (a new session) or --resume FILE (continue one)");
  Resumed resumed;
  if (p.given("resume")) {
    resumed = resume_session(p, o);
  } else {
    if (!p.given("task")) throw UsageError("missing option --task TASK");
    if (!p.given("method")) throw UsageError("missing option --method METHOD");
    o.record_path = p.get("record");
  }
  try {
    validate_task(o.task);
    validate_method(o.method);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  o.seed =
      p.given("seed") ? static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62)) : resumed.seed;
  o.episodes = static_cast<int>(p.get_int("episodes", 1, 1000000));
  o.max_steps = static_cast<int>(p.get_int("max-steps", 0, 100000000));
  o.eval_episodes = static_cast<int>(p.get_int("eval-episodes", 0, 100000));
  o.hg_threshold = p.get_double("hg-threshold", 0.0, 1e9);
  o.model_path = p.get("model");
  const fs::path out = p.get("out");
  if (fs::exists(out) && !p.flag_set("force")) {
    throw UsageError(out.string() + " already exists; choose another --out or pass --force");
  }
  if (o.resume && resumed.episodes >= o.episodes)
    throw UsageError("--resume " + o.record_path + ": the session already holds " +
                     std::to_string(resumed.episodes) +
                     " episodes; give --episodes more than that to continue it");
  o.on_warning = [](const std::string& message) {
    std::fprintf(stderr, "\ncubedagger run: warning: %s\n", message.c_str());
  };
  return o;
}

// The learning run with its progress bars; a failure says that nothing was written to `out`.
RunResult learn_with_progress(const RunOptions& o, const fs::path& out, bool quiet) {
  ProgressBar bar("train " + o.task + "/" + o.method, o.episodes, !quiet);
  std::unique_ptr<ProgressBar> eval_bar;
  RunResult result;
  int eval_done = 0;
  try {
    result = run_learning(
        o,
        [&](const EpisodeRow& r) {
          char status[128];
          std::snprintf(status, sizeof status, "score %.1f  diff %.3f  expert %.0f%%  %.0f steps/s",
                        r.score, r.diff, 100 * r.expert_share, r.steps_per_s);
          bar.update(r.episode + 1, status);
          if (r.episode + 1 == o.episodes) {
            bar.finish();
            if (o.eval_episodes > 0) {
              eval_bar = std::make_unique<ProgressBar>("evaluate", 2LL * o.eval_episodes, !quiet);
            }
          }
        },
        [&](const EvalRow& r) {
          ++eval_done;
          if (eval_bar) eval_bar->update(eval_done, r.disturbed ? "disturbed" : "clean");
        });
  } catch (const Interrupted& e) {
    throw Interrupted(std::string(e.what()) + "\n  Nothing was written to " + out.string());
  } catch (const record::SessionError& e) {
    throw std::runtime_error(std::string(e.what()) + "\n  Nothing was written to " + out.string());
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string(e.what()) +
                             "\n  The run did not finish; nothing was written to " + out.string());
  }
  if (eval_bar) eval_bar->finish();
  return result;
}

// The run's summary on stdout; 1 when the recording had a problem (said on stderr), else 0.
int print_summary(const RunOptions& o, const RunResult& result, const fs::path& out) {
  double score = 0, diff = 0, steps = 0, collect = 0, clean = 0, dist = 0;
  int nc = 0, nd = 0;
  for (const auto& r : result.episodes) {
    score += r.score;
    diff += r.diff;
    steps += r.steps;
    collect += r.collect_s;
  }
  double clean_label = 0, dist_label = 0;
  for (const auto& r : result.evaluation) {
    (r.disturbed ? dist : clean) += r.score;
    (r.disturbed ? dist_label : clean_label) += r.expert_diff;
    ++(r.disturbed ? nd : nc);
  }
  const double n = static_cast<double>(result.episodes.size());
  std::printf("%s/%s seed %llu: %zu episodes, mean score %.2f, mean Diff %.4f\n", o.task.c_str(),
              o.method.c_str(), static_cast<unsigned long long>(o.seed), result.episodes.size(),
              score / n, diff / n);
  if (nc)
    std::printf("  evaluation: clean %.2f, disturbed %.2f (%d episodes each)\n", clean / nc,
                nd ? dist / nd : 0.0, nc);
  if (nc && !result.episodes.empty())
    std::printf(
        "  mean |a - a^expert|: alone on its own states clean %.4f, disturbed %.4f; proposed "
        "on the last training episode's states %.4f\n",
        clean_label / nc, nd ? dist_label / nd : 0.0, result.episodes.back().agent_diff);
  std::printf("  %.0f env steps/s while collecting (with the learner), %.1f s in all\n",
              collect > 0 ? steps / collect : 0.0, result.total_wall_s);
  std::printf("  wrote %s\n", out.string().c_str());
  if (!result.resume_message.empty()) std::printf("  %s\n", result.resume_message.c_str());
  if (!result.record_summary.empty()) std::printf("  %s\n", result.record_summary.c_str());
  if (!result.record_problem.empty()) {
    std::fprintf(stderr, "cubedagger run: error: %s\n", result.record_problem.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

int cmd_run(const Args& args) {
  return guarded("run", [&] {
    ArgParser p("run",
                "One learning run: the simulated expert teaches the agent with METHOD on TASK.\n"
                "Writes DIR/metrics.csv (per episode: score, Diff = mean |a - a^c|, expert\n"
                "share, wall time), DIR/eval.csv (the trained policy alone, clean and\n"
                "disturbed), DIR/policy.cdp and DIR/run.json. DIR appears only when the run\n"
                "finished (written to a temporary folder, then renamed).\n"
                "--record FILE records every training step to a session file; --resume FILE\n"
                "continues such a session up to --episodes episodes in all.");
    declare_options(p);
    if (!p.parse(args)) return 0;
    install_interrupt_handler();
    const RunOptions o = run_options(p);
    const fs::path out = p.get("out");
    const RunResult result = learn_with_progress(o, out, p.flag_set("quiet"));
    write_run_dir(out, o, result, p.flag_set("force"));
    return print_summary(o, result, out);
  });
}

}  // namespace cubedagger::cli
