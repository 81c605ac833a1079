// `cubedagger eval`: deploy a trained policy alone (or the expert, or zero actions, as baselines)
// with and without the paper's disturbance.

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/record/json.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "cubedagger/study/progress.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

namespace fs = std::filesystem;

namespace {

// The task a run directory's run.json names, "" if none.
std::string task_from_run_json(const fs::path& policy) {
  const fs::path json = policy.parent_path() / "run.json";
  if (!fs::exists(json)) return "";
  const record::Json run = record::json_parse(read_text(json), json.string());
  const record::Json& task = record::json_member(run, "task");
  return task.is_string() ? task.get<std::string>() : std::string();
}

}  // namespace

int cmd_eval(const Args& args) {
  return guarded("eval", [&] {
    ArgParser p("eval",
                "Deploy a trained policy alone (its method's deployment: the ensemble mean for\n"
                "EnsembleDAgger and the baselines, the consensus of its K candidates for C2 and\n"
                "C3; no exploration noise), with and without the paper's disturbance: each action\n"
                "dimension is, with probability 5 % per step, replaced by (or, with --disturbance\n"
                "add, added to) a uniform random value up to the largest action of that\n"
                "dimension (half of it for the HalfCheetah).\n"
                "--actor expert / zero evaluate the simulated expert / zero actions instead (the\n"
                "baselines a study normalises by).");
    p.option("policy", "FILE", "trained policy (policy.cdp written by `cubedagger run`)")
        .option("actor", "WHO", "policy, expert or zero", "policy")
        .option("task", "TASK", "task (default: the one in run.json beside the policy)")
        .option("episodes", "N", "episodes per variant", "5")
        .option("seed", "S", "seed of the initial states and the disturbance", "0")
        .option("max-steps", "N", "cap on steps per episode (0 = the task's episode length)", "0")
        .option("variants", "LIST", "clean, disturbed or both", "clean,disturbed")
        .option("out", "DIR", "write DIR/eval.csv and DIR/run.json (atomically, with DONE)")
        .option("model", "FILE", "MJCF file replacing the task's model")
        .flag("force", "replace DIR if it exists")
        .flag("quiet", "no progress bar");
    add_departure_options(p, /*training=*/false);
    if (!p.parse(args)) return 0;
    const Departures departures = departures_from(p, /*training=*/false);
    const std::string actor_name = p.get("actor");
    Actor actor;
    if (actor_name == "policy") {
      actor = Actor::kPolicy;
    } else if (actor_name == "expert") {
      actor = Actor::kExpert;
    } else if (actor_name == "zero") {
      actor = Actor::kZero;
    } else {
      throw UsageError("unknown --actor '" + actor_name + "' (policy, expert or zero)");
    }
    const std::string policy_path = p.get("policy");
    if (actor == Actor::kPolicy && policy_path.empty()) {
      throw UsageError("--policy FILE is needed (or --actor expert / --actor zero)");
    }
    if (actor != Actor::kPolicy && !policy_path.empty()) {
      throw UsageError("--policy is only used with --actor policy");
    }
    std::string task = p.get("task");
    if (task.empty() && !policy_path.empty()) task = task_from_run_json(policy_path);
    if (task.empty()) throw UsageError("missing option --task TASK");
    try {
      validate_task(task);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    bool clean = false, disturbed = false;
    for (const auto& v : p.get_list("variants")) {
      if (v == "clean") {
        clean = true;
      } else if (v == "disturbed") {
        disturbed = true;
      } else {
        throw UsageError("unknown variant '" + v + "' in --variants (clean, disturbed)");
      }
    }
    const int episodes = static_cast<int>(p.get_int("episodes", 1, 1000000));
    const auto seed = static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62));
    const int max_steps = static_cast<int>(p.get_int("max-steps", 0, 100000000));
    const fs::path out = p.get("out");
    const bool force = p.flag_set("force");
    if (!out.empty() && fs::exists(out) && !force) {
      throw UsageError(out.string() + " already exists; choose another --out or pass --force");
    }

    auto env = sim::make_task(task, p.get("model"));
    std::unique_ptr<Engine> engine;
    std::unique_ptr<Expert> expert;
    if (actor == Actor::kPolicy) {
      if (!fs::exists(policy_path)) {
        throw std::runtime_error(policy_path + ": no such file (give the policy.cdp of a run)");
      }
      engine = engine_for_policy(load_policy_file(policy_path), *env, policy_path, departures);
      expert = sim::make_expert(task);  // labels the states the policy visits (expert_diff)
    } else if (actor == Actor::kExpert) {
      expert = sim::make_expert(task);
    }
    ProgressBar bar("eval " + task + "/" + actor_name,
                    static_cast<long long>(episodes) * ((clean ? 1 : 0) + (disturbed ? 1 : 0)),
                    !p.flag_set("quiet"));
    int done = 0;
    const auto rows = evaluate(
        *env, actor, engine.get(), expert.get(), seed, episodes, max_steps, clean, disturbed,
        [&](const EvalRow& r) { bar.update(++done, r.disturbed ? "disturbed" : "clean"); },
        departures.disturbance);
    bar.finish();

    std::vector<double> c, d;
    for (const auto& r : rows) (r.disturbed ? d : c).push_back(r.score);
    std::printf("%s on %s (%d episodes per variant):\n", actor_name.c_str(), task.c_str(),
                episodes);
    for (int k = 0; k < 2; ++k) {
      const auto& v = k ? d : c;
      if (v.empty()) continue;
      const Stat s = stat_of(v);
      std::printf("  %-9s score %.3f +- %.3f (min %.3f, max %.3f)\n", k ? "disturbed" : "clean",
                  s.mean, s.std, s.min, s.max);
    }
    if (!out.empty()) {
      fs::path parent = out.parent_path();
      if (parent.empty()) parent = ".";
      fs::create_directories(parent);
      const fs::path tmp =
          parent / (out.filename().string() + ".tmp-" + std::to_string(::getpid()));
      fs::remove_all(tmp);
      fs::create_directories(tmp);
      Table t(eval_header());
      for (const auto& r : rows) t.add_row(to_cells(r));
      write_text_atomic(tmp / "eval.csv", t.to_csv());
      record::Json run = {{"task", task},         {"actor", actor_name},    {"policy", policy_path},
                          {"episodes", episodes}, {"max_steps", max_steps}, {"seed", seed}};
      departures.add_json_members(run);
      write_text_atomic(tmp / "run.json", record::json_dump(run, 2));
      write_text_atomic(tmp / kDoneMarker, "finished\n");
      if (fs::exists(out)) fs::remove_all(out);
      fs::rename(tmp, out);
      std::printf("  wrote %s\n", out.string().c_str());
    }
    return 0;
  });
}

}  // namespace cubedagger::cli
