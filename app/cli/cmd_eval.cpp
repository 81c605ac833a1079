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

// What is evaluated, how often and where its results go, as the options give it.
struct EvalRequest {
  Actor actor = Actor::kPolicy;
  std::string actor_name, policy_path, task;
  bool clean = false, disturbed = false;
  int episodes = 0, max_steps = 0;
  std::uint64_t seed = 0;
  fs::path out;
  Departures departures;
};

void declare_options(ArgParser& p) {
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
}

// The actor, its policy file and its task (from run.json beside the policy when not given).
void read_actor_and_task(const ArgParser& p, EvalRequest& r) {
  r.actor_name = p.get("actor");
  if (r.actor_name == "policy") {
    r.actor = Actor::kPolicy;
  } else if (r.actor_name == "expert") {
    r.actor = Actor::kExpert;
  } else if (r.actor_name == "zero") {
    r.actor = Actor::kZero;
  } else {
    throw UsageError("unknown --actor '" + r.actor_name + "' (policy, expert or zero)");
  }
  r.policy_path = p.get("policy");
  if (r.actor == Actor::kPolicy && r.policy_path.empty()) {
    throw UsageError("--policy FILE is needed (or --actor expert / --actor zero)");
  }
  if (r.actor != Actor::kPolicy && !r.policy_path.empty()) {
    throw UsageError("--policy is only used with --actor policy");
  }
  r.task = p.get("task");
  if (r.task.empty() && !r.policy_path.empty()) r.task = task_from_run_json(r.policy_path);
  if (r.task.empty()) throw UsageError("missing option --task TASK");
  try {
    validate_task(r.task);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

EvalRequest read_request(const ArgParser& p) {
  EvalRequest r;
  r.departures = departures_from(p, /*training=*/false);
  read_actor_and_task(p, r);
  for (const auto& v : p.get_list("variants")) {
    if (v == "clean") {
      r.clean = true;
    } else if (v == "disturbed") {
      r.disturbed = true;
    } else {
      throw UsageError("unknown variant '" + v + "' in --variants (clean, disturbed)");
    }
  }
  r.episodes = static_cast<int>(p.get_int("episodes", 1, 1000000));
  r.seed = static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62));
  r.max_steps = static_cast<int>(p.get_int("max-steps", 0, 100000000));
  r.out = p.get("out");
  if (!r.out.empty() && fs::exists(r.out) && !p.flag_set("force")) {
    throw UsageError(r.out.string() + " already exists; choose another --out or pass --force");
  }
  return r;
}

// Each variant's mean, std, min and max score.
void print_scores(const EvalRequest& r, const std::vector<EvalRow>& rows) {
  std::vector<double> c, d;
  for (const auto& row : rows) (row.disturbed ? d : c).push_back(row.score);
  std::printf("%s on %s (%d episodes per variant):\n", r.actor_name.c_str(), r.task.c_str(),
              r.episodes);
  for (int k = 0; k < 2; ++k) {
    const auto& v = k ? d : c;
    if (v.empty()) continue;
    const Stat s = stat_of(v);
    std::printf("  %-9s score %.3f +- %.3f (min %.3f, max %.3f)\n", k ? "disturbed" : "clean",
                s.mean, s.std, s.min, s.max);
  }
}

// DIR/eval.csv, DIR/run.json and DONE, written in a temporary folder renamed into place.
void write_results(const EvalRequest& r, const std::vector<EvalRow>& rows) {
  fs::path parent = r.out.parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent);
  const fs::path tmp = parent / (r.out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  Table t(eval_header());
  for (const auto& row : rows) t.add_row(to_cells(row));
  write_text_atomic(tmp / "eval.csv", t.to_csv());
  record::Json run = {{"task", r.task},           {"actor", r.actor_name},
                      {"policy", r.policy_path},  {"episodes", r.episodes},
                      {"max_steps", r.max_steps}, {"seed", r.seed}};
  r.departures.add_json_members(run);
  write_text_atomic(tmp / "run.json", record::json_dump(run, 2));
  write_text_atomic(tmp / kDoneMarker, "finished\n");
  if (fs::exists(r.out)) fs::remove_all(r.out);
  fs::rename(tmp, r.out);
  std::printf("  wrote %s\n", r.out.string().c_str());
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
    declare_options(p);
    if (!p.parse(args)) return 0;
    const EvalRequest r = read_request(p);

    auto env = sim::make_task(r.task, p.get("model"));
    std::unique_ptr<Engine> engine;
    std::unique_ptr<Expert> expert;
    if (r.actor == Actor::kPolicy) {
      if (!fs::exists(r.policy_path)) {
        throw std::runtime_error(r.policy_path + ": no such file (give the policy.cdp of a run)");
      }
      engine =
          engine_for_policy(load_policy_file(r.policy_path), *env, r.policy_path, r.departures);
      expert = sim::make_expert(r.task);  // labels the states the policy visits (expert_diff)
    } else if (r.actor == Actor::kExpert) {
      expert = sim::make_expert(r.task);
    }
    ProgressBar bar(
        "eval " + r.task + "/" + r.actor_name,
        static_cast<long long>(r.episodes) * ((r.clean ? 1 : 0) + (r.disturbed ? 1 : 0)),
        !p.flag_set("quiet"));
    int done = 0;
    const auto rows = evaluate(
        *env, r.actor, engine.get(), expert.get(), r.seed, r.episodes, r.max_steps, r.clean,
        r.disturbed,
        [&](const EvalRow& row) { bar.update(++done, row.disturbed ? "disturbed" : "clean"); },
        r.departures.disturbance);
    bar.finish();
    print_scores(r, rows);
    if (!r.out.empty()) write_results(r, rows);
    return 0;
  });
}

}  // namespace cubedagger::cli
