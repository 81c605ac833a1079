#include "cubedagger/study/study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "cubedagger/core_info.hpp"
#include "cubedagger/names.hpp"
#include "cubedagger/options/options.hpp"
#include "cubedagger/record/json.hpp"

namespace cubedagger::study {

using options::parse_int;
using options::UsageError;

namespace generated {
const char* build_commit();
const char* build_compiler();
const char* build_flags();
}  // namespace generated

BuildFingerprint this_build() {
  BuildFingerprint f;
  f.commit = generated::build_commit();
  f.compiler = generated::build_compiler();
  f.flags = generated::build_flags();
  // The kernels run in the core library, which may be another x86-64 level than this program.
  f.simd = core_simd_instruction_sets();
  f.core_library = core_library_path();
  std::ifstream in("/proc/cpuinfo");
  std::string line, flags;
  while (std::getline(in, line)) {
    auto value = [&]() {
      const auto c = line.find(':');
      return c == std::string::npos ? std::string()
                                    : line.substr(line.find_first_not_of(' ', c + 1));
    };
    if (f.cpu_model.empty() && line.rfind("model name", 0) == 0) f.cpu_model = value();
    if (flags.empty() && line.rfind("flags", 0) == 0) flags = value();
    if (!f.cpu_model.empty() && !flags.empty()) break;
  }
  std::set<std::string> keep;
  std::istringstream words(flags);
  for (std::string w; words >> w;) {
    if (w.rfind("sse", 0) == 0 || w.rfind("avx", 0) == 0 || w.rfind("amx", 0) == 0 || w == "fma" ||
        w == "f16c" || w == "bmi1" || w == "bmi2" || w == "popcnt" || w == "abm" || w == "movbe" ||
        w == "ssse3" || w == "fma4" || w == "xop")
      keep.insert(w);
  }
  for (const auto& w : keep) f.cpu_simd += (f.cpu_simd.empty() ? "" : " ") + w;
  return f;
}

std::string fingerprint_json(const BuildFingerprint& f, const std::string& command) {
  record::Json j = {
      {"commit", f.commit},    {"compiler", f.compiler},         {"flags", f.flags},
      {"simd", f.simd},        {"core_library", f.core_library}, {"cpu_model", f.cpu_model},
      {"cpu_simd", f.cpu_simd}};
  if (!command.empty()) j["command"] = command;
  return record::json_dump(j, 2);
}

namespace fs = std::filesystem;

void add_departure_options(options::ArgParser& p, bool training) {
  p.option("deploy", "HOW",
           "the trained policy acting alone: mean (the ensemble mean) or consensus (the Lp\n"
           "      consensus of its K candidates); default: the method's own (mean for EV1, EV2,\n"
           "      C1, BC, DAgger, HG-DAgger as in EnsembleDAgger; consensus for C2, C3, Agent)");
  if (training) {
    p.option("gate-norm", "NORM",
             "switching gates (EV1, EV2, C1): ensembledagger (||a^pi - a||_2 and the root of the\n"
             "      member variance averaged over dimensions) or max (max norms over dimensions)",
             to_string(GateNorm::kEnsembleDAgger));
    p.option("multiplier-lr-scale", "X",
             "learning rate of the lambda and delta heads relative to the policy's: a number,\n"
             "      paper (1, AdaTerm's default for every parameter) or slow (0.01)",
             multiplier_lr_scale_names()[0].name);
    p.option(
        "normalization", "KIND",
        "the policy's input normalisation: none (the paper's), first-epoch (fitted to the\n"
        "      first epoch's dataset, then kept) or every-epoch (re-fitted to the whole dataset\n"
        "      before every epoch, per state dimension)",
        to_string(InputNormalization::kNone));
    p.option("normalization-floor", "X",
             "smallest std the normalisation divides by (first-epoch, every-epoch)", "1e-3");
  }
  p.option("disturbance", "MODE",
           "the evaluation's disturbance replaces the action entry (replace) or is added to it "
           "(add)",
           to_string(DisturbanceMode::kReplace));
}

Departures departures_from(const options::ArgParser& p, bool training) {
  Departures d;
  try {
    if (p.given("deploy")) {
      d.deployment = p.get("deploy");
      deployment_from(d.deployment);
    }
    d.disturbance = disturbance_mode_from(p.get("disturbance"));
    if (training) {
      d.gate_norm = to_string(gate_norm_from(p.get("gate-norm")));
      if (auto named = multiplier_lr_scale_from_name(p.get("multiplier-lr-scale")))
        d.multiplier_lr_scale = *named;
      else
        d.multiplier_lr_scale = p.get_double("multiplier-lr-scale", 1e-9, 1e9);
      d.normalization = input_normalization_from_string(p.get("normalization"));
      d.normalization_floor = p.get_double("normalization-floor", 1e-12, 1e9);
      if (d.normalization == InputNormalization::kNone && p.given("normalization-floor"))
        throw UsageError(
            "--normalization-floor has no effect with --normalization none; give "
            "--normalization first-epoch or every-epoch, or leave the floor out");
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return d;
}

std::vector<std::string> paper_conditions() { return {"EV1", "EV2", "C1", "C2", "C3"}; }

SweepPlan preset_plan(const std::string& name) {
  SweepPlan plan;
  plan.preset = name;
  plan.tasks = {"pusher", "halfcheetah-headstand", "hexaant"};
  plan.methods = paper_conditions();
  if (name == "quick") {
    for (std::uint64_t s = 0; s < 3; ++s) plan.seeds.push_back(s);
    plan.episodes = 20;
    plan.max_steps = 0;
    plan.eval_episodes = 20;
    plan.baseline_episodes = 20;
  } else if (name == "full") {
    for (std::uint64_t s = 0; s < 21; ++s) plan.seeds.push_back(s);
    plan.episodes = 50;
    plan.max_steps = 0;
    plan.eval_episodes = 20;
    plan.baseline_episodes = 42;
  } else {
    throw UsageError("unknown preset '" + name + "' (known presets: quick, full)");
  }
  return plan;
}

std::vector<Job> plan_jobs(const SweepPlan& plan, const fs::path& dir) {
  std::vector<Job> jobs;
  const std::string steps = std::to_string(plan.max_steps);
  for (const auto& task : plan.tasks) {
    for (const char* actor : {"expert", "zero"}) {
      Job j;
      j.label = task + "/" + actor;
      j.out = dir / "baselines" / task / actor;
      j.log = dir / "logs" / ("baseline-" + task + "-" + actor + ".log");
      j.args = {"eval",
                "--task",
                task,
                "--actor",
                actor,
                "--episodes",
                std::to_string(plan.baseline_episodes),
                "--max-steps",
                steps,
                "--seed",
                "1000",
                "--out",
                j.out.string(),
                "--quiet"};
      if (plan.departures.disturbance != sim::DisturbanceMode::kReplace) {
        j.args.insert(j.args.end(), {"--disturbance", to_string(plan.departures.disturbance)});
      }
      jobs.push_back(j);
    }
  }
  const std::vector<std::string> extra = plan.departures.args();
  for (auto seed : plan.seeds) {
    for (const auto& task : plan.tasks) {
      for (const auto& method : plan.methods) {
        Job j;
        const std::string s = std::to_string(seed);
        j.label = task + "/" + method + "/seed-" + s;
        j.out = dir / "runs" / task / method / ("seed-" + s);
        j.log = dir / "logs" / (task + "-" + method + "-seed-" + s + ".log");
        j.args = {"run",
                  "--task",
                  task,
                  "--method",
                  method,
                  "--seed",
                  s,
                  "--episodes",
                  std::to_string(plan.episodes),
                  "--max-steps",
                  steps,
                  "--eval-episodes",
                  std::to_string(plan.eval_episodes),
                  "--out",
                  j.out.string(),
                  "--quiet"};
        j.args.insert(j.args.end(), extra.begin(), extra.end());
        jobs.push_back(j);
      }
    }
  }
  return jobs;
}

std::string plan_to_json(const SweepPlan& plan) {
  record::Json j = {{"preset", plan.preset},
                    {"tasks", plan.tasks},
                    {"methods", plan.methods},
                    {"seeds", plan.seeds},
                    {"episodes", plan.episodes},
                    {"max_steps", plan.max_steps},
                    {"eval_episodes", plan.eval_episodes},
                    {"baseline_episodes", plan.baseline_episodes}};
  plan.departures.add_json_members(j);
  return record::json_dump(j, 2);
}

namespace {

// The numeric member `key` of a JSON object; NaN when absent or not a number.
double number_member(const record::Json& j, const std::string& key) {
  const record::Json& v = record::json_member(j, key);
  return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();
}

// The strings of the array member `key` of a JSON object (other entries are skipped).
std::vector<std::string> string_members(const record::Json& j, const std::string& key) {
  std::vector<std::string> out;
  const record::Json& v = record::json_member(j, key);
  if (!v.is_array()) return out;
  for (const auto& item : v)
    if (item.is_string()) out.push_back(item.get<std::string>());
  return out;
}

// The string member `key` of a JSON object; "" when absent or not a string.
std::string string_member(const record::Json& j, const std::string& key) {
  const record::Json& v = record::json_member(j, key);
  return v.is_string() ? v.get<std::string>() : std::string();
}

record::Json read_json(const fs::path& file) {
  return record::json_parse(read_text(file), file.string());
}

}  // namespace

void write_or_check_plan(const SweepPlan& plan, const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path file = dir / "study.json";
  if (fs::exists(file)) {
    const record::Json old = read_json(file);
    const record::Json wanted = record::json_parse(plan_to_json(plan));
    for (const char* key : {"episodes", "max_steps", "eval_episodes", "baseline_episodes"}) {
      const double was = number_member(old, key);
      const double now = number_member(wanted, key);
      if (!std::isnan(was) && was != now) {
        std::ostringstream msg;
        msg << dir.string() << " holds a study with " << key << " = " << was
            << ", this sweep asks for " << now
            << "; their runs would not be comparable. Use another --out, or the same settings";
        throw std::runtime_error(msg.str());
      }
    }
    for (const char* key : {"deployment", "gate_norm", "disturbance", "normalization"}) {
      std::string was = string_member(old, key);
      const std::string now = string_member(wanted, key);
      // Studies written before the choice existed used the engine's every-epoch fit.
      if (was.empty() && std::string(key) == "normalization" && old.is_object() && !old.empty())
        was = to_string(InputNormalization::kEveryEpoch);
      if (!was.empty() && was != now) {
        throw std::runtime_error(dir.string() + " holds a study with " + key + " = " + was +
                                 ", this sweep asks for " + now +
                                 "; their runs would not be comparable. Use another --out, or "
                                 "the same settings");
      }
    }
    for (const char* key : {"multiplier_lr_scale", "normalization_floor"}) {
      const double was = number_member(old, key);
      const double now = number_member(wanted, key);
      if (!std::isnan(was) && was != now) {
        std::ostringstream msg;
        msg << dir.string() << " holds a study with " << key << " = " << was
            << ", this sweep asks for " << now
            << "; their runs would not be comparable. Use another --out, or the same settings";
        throw std::runtime_error(msg.str());
      }
    }
    // Keep the union of tasks, methods and seeds so that a study grown in steps stays one plan.
    SweepPlan merged = plan;
    for (const auto& t : string_members(old, "tasks")) {
      if (std::find(merged.tasks.begin(), merged.tasks.end(), t) == merged.tasks.end()) {
        merged.tasks.push_back(t);
      }
    }
    for (const auto& m : string_members(old, "methods")) {
      if (std::find(merged.methods.begin(), merged.methods.end(), m) == merged.methods.end()) {
        merged.methods.push_back(m);
      }
    }
    write_text_atomic(file, plan_to_json(merged));
    return;
  }
  write_text_atomic(file, plan_to_json(plan));
}

std::string self_exe() {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("cubedagger") : p.string();
}

void record_provenance(const std::filesystem::path& dir, const std::vector<std::string>& args,
                       const std::string& log_name) {
  const BuildFingerprint f = this_build();
  const std::string command = shell_command(self_exe(), args);
  write_text_atomic(dir / "build.json", fingerprint_json(f, command));
  std::ofstream log(dir / log_name, std::ios::app);
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  log << stamp << " commit=" << f.commit << " simd=\"" << f.simd << "\" command: " << command
      << "\n";
}

std::string shell_command(const std::string& exe, const std::vector<std::string>& args) {
  auto quote = [](const std::string& s) {
    bool plain = !s.empty();
    for (char c : s) {
      plain = plain && (std::isalnum(static_cast<unsigned char>(c)) ||
                        std::string("-_./=:,+@").find(c) != std::string::npos);
    }
    if (plain) return s;
    std::string q(1, '\'');
    for (char c : s) {
      if (c == '\'') {
        q.append("'\\''");
      } else {
        q.push_back(c);
      }
    }
    q.push_back('\'');
    return q;
  };
  std::string out = quote(exe);
  for (const auto& a : args) {
    out.push_back(' ');
    out.append(quote(a));
  }
  return out;
}

double normalise(double x, double zero, double expert) {
  const double span = expert - zero;
  if (!(std::abs(span) > 1e-12)) return std::numeric_limits<double>::quiet_NaN();
  return (x - zero) / span;
}

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  double sum = 0;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -s.min;
  for (double x : v) {
    if (std::isnan(x)) continue;
    ++s.n;
    sum += x;
    s.min = std::min(s.min, x);
    s.max = std::max(s.max, x);
  }
  if (s.n == 0) {
    s.mean = s.std = s.min = s.max = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  s.mean = sum / s.n;
  double ss = 0;
  for (double x : v) {
    if (!std::isnan(x)) ss += (x - s.mean) * (x - s.mean);
  }
  s.std = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  return s;
}

namespace {

struct EvalSplit {
  std::vector<double> clean, disturbed;
  std::vector<double> clean_expert_diff;  ///< empty when eval.csv has no expert_diff column
};

EvalSplit read_eval(const fs::path& file) {
  Table t = Table::read(file, {"disturbed", "score"});
  EvalSplit out;
  const bool has_expert_diff = t.has_column("expert_diff");
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const bool disturbed = t.number(r, "disturbed") != 0;
    (disturbed ? out.disturbed : out.clean).push_back(t.number(r, "score"));
    if (!disturbed && has_expert_diff) out.clean_expert_diff.push_back(t.number(r, "expert_diff"));
  }
  return out;
}

// The expert and zero-action baselines of every task whose two evaluations are finished.
std::map<std::string, Baseline> read_baselines(const fs::path& dir) {
  std::map<std::string, Baseline> baselines;
  if (!fs::is_directory(dir / "baselines")) return baselines;
  for (const auto& task_dir : fs::directory_iterator(dir / "baselines")) {
    if (!task_dir.is_directory()) continue;
    const fs::path expert = task_dir.path() / "expert";
    const fs::path zero = task_dir.path() / "zero";
    if (!fs::exists(expert / "DONE") || !fs::exists(zero / "DONE")) continue;
    const auto e = read_eval(expert / "eval.csv");
    const auto z = read_eval(zero / "eval.csv");
    Baseline b;
    const Stat ec = stat_of(e.clean), ed = stat_of(e.disturbed);
    const Stat zc = stat_of(z.clean), zd = stat_of(z.disturbed);
    if (ec.n == 0 || ed.n == 0 || zc.n == 0 || zd.n == 0) {
      throw std::runtime_error((expert / "eval.csv").string() +
                               ": a baseline needs clean and disturbed episodes");
    }
    b.present = true;
    b.expert_clean_mean = ec.mean;
    b.expert_clean_min = ec.min;
    b.expert_disturbed_mean = ed.mean;
    b.expert_disturbed_min = ed.min;
    b.zero_clean_mean = zc.mean;
    b.zero_disturbed_mean = zd.mean;
    baselines[task_dir.path().filename().string()] = b;
  }
  return baselines;
}

// A finished run's raw figures: its training scores and Diff (overall, in its second half and
// after the warm-up), its evaluation, and its speed. `p` is its seed-<s> folder. Returns the
// statistics of its disturbed evaluation.
Stat read_run_figures(const fs::path& p, RunData& run) {
  Table m = Table::read(p / "metrics.csv", {"episode", "score", "diff", "expert_share"});
  run.score = m.column("score");
  run.diff = m.column("diff");
  run.expert_share = m.column("expert_share");
  if (run.score.empty()) {
    throw std::runtime_error((p / "metrics.csv").string() + ": no episodes");
  }
  run.retention_raw = stat_of(run.score).mean;
  run.diff_mean = stat_of(run.diff).mean;
  const std::size_t half = run.diff.size() / 2;
  run.diff_late = stat_of(std::vector<double>(run.diff.begin() + long(half), run.diff.end())).mean;
  std::size_t first = 0;
  while (first < run.expert_share.size() && run.expert_share[first] >= 1.0 - kAgentActsShare)
    ++first;
  run.expert_share_mean = stat_of(run.expert_share).mean;
  run.warmup_episodes = static_cast<int>(first);
  run.retention_after_warmup_raw =
      first < run.score.size()
          ? stat_of(std::vector<double>(run.score.begin() + long(first), run.score.end())).mean
          : std::numeric_limits<double>::quiet_NaN();
  const auto ev = read_eval(p / "eval.csv");
  const Stat disturbed = stat_of(ev.disturbed);
  run.robustness_raw = disturbed.mean;
  run.clean_raw = stat_of(ev.clean).mean;
  run.imitation_error = ev.clean_expert_diff.empty() ? std::numeric_limits<double>::quiet_NaN()
                                                     : stat_of(ev.clean_expert_diff).mean;
  if (fs::exists(p / "run.json")) {
    const record::Json json = read_json(p / "run.json");
    run.steps_per_s = number_member(json, "collect_steps_per_s");
    run.wall_s = number_member(json, "wall_s");
  }
  return disturbed;
}

// Retention, Robustness and the others normalised by the task's baselines (NaN without them).
// `disturbed`: the statistics of its disturbed evaluation.
void normalise_run(RunData& run, const Stat& disturbed,
                   const std::map<std::string, Baseline>& baselines) {
  auto b = baselines.find(run.task);
  if (b == baselines.end()) {
    run.retention = run.robustness = run.clean = run.retention_after_warmup = run.disturbance_cost =
        run.robustness_sampling_var = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  const Baseline& base = b->second;
  run.retention = normalise(run.retention_raw, base.zero_clean_mean, base.expert_clean_mean);
  run.robustness =
      normalise(run.robustness_raw, base.zero_disturbed_mean, base.expert_disturbed_mean);
  run.clean = normalise(run.clean_raw, base.zero_clean_mean, base.expert_clean_mean);
  run.disturbance_cost =
      (run.clean_raw - run.robustness_raw) / (base.expert_clean_mean - base.zero_clean_mean);
  const double range = base.expert_disturbed_mean - base.zero_disturbed_mean;
  run.robustness_sampling_var =
      disturbed.n > 1 ? disturbed.std * disturbed.std / (double(disturbed.n) * range * range)
                      : std::numeric_limits<double>::quiet_NaN();
  run.retention_after_warmup =
      normalise(run.retention_after_warmup_raw, base.zero_clean_mean, base.expert_clean_mean);
}

// Every finished run under DIR/runs/<task>/<method>/seed-<s>/ (the others are skipped).
std::vector<RunData> read_runs(const fs::path& dir,
                               const std::map<std::string, Baseline>& baselines) {
  std::vector<RunData> runs;
  if (!fs::is_directory(dir / "runs")) return runs;
  for (const auto& task_dir : fs::directory_iterator(dir / "runs")) {
    if (!task_dir.is_directory()) continue;
    for (const auto& method_dir : fs::directory_iterator(task_dir.path())) {
      if (!method_dir.is_directory()) continue;
      for (const auto& seed_dir : fs::directory_iterator(method_dir.path())) {
        const fs::path p = seed_dir.path();
        const std::string name = p.filename().string();
        if (name.rfind("seed-", 0) != 0 || name.find(".tmp-") != std::string::npos) continue;
        if (!fs::exists(p / "DONE")) continue;
        RunData run;
        run.task = task_dir.path().filename().string();
        run.method = method_dir.path().filename().string();
        long long seed = 0;
        if (!parse_int(name.substr(5), seed)) continue;
        run.seed = static_cast<std::uint64_t>(seed);
        const Stat disturbed = read_run_figures(p, run);
        normalise_run(run, disturbed, baselines);
        runs.push_back(std::move(run));
      }
    }
  }
  return runs;
}

// The tasks and methods found, in the plan's order (methods: the paper's conditions first),
// then the others in name order.
void order_tasks_and_methods(const fs::path& dir, StudyData& data) {
  std::vector<std::string> plan_tasks, plan_methods;
  if (fs::exists(dir / "study.json")) {
    const record::Json plan = read_json(dir / "study.json");
    plan_tasks = string_members(plan, "tasks");
    plan_methods = string_members(plan, "methods");
  }
  std::set<std::string> tasks_seen, methods_seen;
  for (const auto& run : data.runs) {
    tasks_seen.insert(run.task);
    methods_seen.insert(run.method);
  }
  for (const auto& t : plan_tasks) {
    if (tasks_seen.count(t)) data.tasks.push_back(t);
  }
  for (const auto& t : tasks_seen) {
    if (std::find(data.tasks.begin(), data.tasks.end(), t) == data.tasks.end()) {
      data.tasks.push_back(t);
    }
  }
  std::vector<std::string> order = paper_conditions();
  for (const auto& m : plan_methods) order.push_back(m);
  for (const auto& m : order) {
    if (methods_seen.count(m) &&
        std::find(data.methods.begin(), data.methods.end(), m) == data.methods.end()) {
      data.methods.push_back(m);
    }
  }
  for (const auto& m : methods_seen) {
    if (std::find(data.methods.begin(), data.methods.end(), m) == data.methods.end()) {
      data.methods.push_back(m);
    }
  }
}

}  // namespace

StudyData load_study(const fs::path& dir) {
  if (!fs::is_directory(dir)) {
    throw std::runtime_error(dir.string() + ": no such directory (give the --out of a sweep)");
  }
  StudyData data;
  data.baselines = read_baselines(dir);
  data.runs = read_runs(dir, data.baselines);
  if (data.runs.empty()) {
    throw std::runtime_error(dir.string() +
                             ": no finished run found (expected runs/<task>/<method>/seed-<s>/DONE;"
                             " run `cubedagger sweep --out " +
                             dir.string() + "` first)");
  }
  order_tasks_and_methods(dir, data);
  std::sort(data.runs.begin(), data.runs.end(), [](const RunData& a, const RunData& b) {
    return std::tie(a.task, a.method, a.seed) < std::tie(b.task, b.method, b.seed);
  });
  return data;
}

Table summary_table(const StudyData& data) {
  Table t({"task", "method", "n", "retention_mean", "retention_std", "robustness_mean",
           "robustness_std", "retention_raw_mean", "robustness_raw_mean", "clean_mean", "clean_std",
           "clean_raw_mean", "retention_after_warmup_mean", "retention_after_warmup_std",
           "warmup_episodes_mean", "diff_mean", "diff_late_mean"});
  auto add = [&](const std::string& task, const std::string& method) {
    std::vector<double> ret, rob, ret_raw, rob_raw, clean, clean_raw, after, warm, diff, late;
    for (const auto& r : data.runs) {
      if (r.method != method || (task != "all" && r.task != task)) continue;
      ret.push_back(r.retention);
      rob.push_back(r.robustness);
      clean.push_back(r.clean);
      after.push_back(r.retention_after_warmup);
      warm.push_back(r.warmup_episodes);
      diff.push_back(r.diff_mean);
      late.push_back(r.diff_late);
      ret_raw.push_back(task == "all" ? std::nan("") : r.retention_raw);
      rob_raw.push_back(task == "all" ? std::nan("") : r.robustness_raw);
      clean_raw.push_back(task == "all" ? std::nan("") : r.clean_raw);
    }
    if (ret.empty()) return;
    const Stat a = stat_of(ret), b = stat_of(rob), c = stat_of(clean), w = stat_of(after);
    t.add_row({task, method, std::to_string(ret.size()), fmt(a.mean), fmt(a.std), fmt(b.mean),
               fmt(b.std), fmt(stat_of(ret_raw).mean), fmt(stat_of(rob_raw).mean), fmt(c.mean),
               fmt(c.std), fmt(stat_of(clean_raw).mean), fmt(w.mean), fmt(w.std),
               fmt(stat_of(warm).mean), fmt(stat_of(diff).mean), fmt(stat_of(late).mean)});
  };
  for (const auto& task : data.tasks) {
    for (const auto& m : data.methods) add(task, m);
  }
  if (data.tasks.size() > 1) {
    for (const auto& m : data.methods) add("all", m);
  }
  return t;
}

Table runs_table(const StudyData& data) {
  Table t({"task", "method", "seed", "retention", "robustness", "retention_raw", "robustness_raw",
           "clean_eval_raw", "steps_per_s", "wall_s", "clean", "retention_after_warmup",
           "warmup_episodes", "diff_mean", "diff_late"});
  for (const auto& r : data.runs) {
    t.add_row({r.task, r.method, std::to_string(r.seed), fmt(r.retention), fmt(r.robustness),
               fmt(r.retention_raw), fmt(r.robustness_raw), fmt(r.clean_raw), fmt(r.steps_per_s),
               fmt(r.wall_s), fmt(r.clean), fmt(r.retention_after_warmup),
               std::to_string(r.warmup_episodes), fmt(r.diff_mean), fmt(r.diff_late)});
  }
  return t;
}

std::string summary_markdown(const StudyData& data) {
  const Table t = summary_table(data);
  std::ostringstream o;
  o << "| task | condition | n | Retention (mean ± std) | Retention after warm-up | "
       "Robustness: agent alone, disturbed | Agent alone, undisturbed | warm-up episodes | "
       "Diff |\n"
    << "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  o << std::fixed << std::setprecision(3);
  for (std::size_t r = 0; r < t.rows(); ++r) {
    o << "| " << t.cell(r, "task") << " | " << t.cell(r, "method") << " | " << t.cell(r, "n")
      << " | " << t.number(r, "retention_mean") << " ± " << t.number(r, "retention_std") << " | "
      << t.number(r, "retention_after_warmup_mean") << " ± "
      << t.number(r, "retention_after_warmup_std") << " | " << t.number(r, "robustness_mean")
      << " ± " << t.number(r, "robustness_std") << " | " << t.number(r, "clean_mean") << " ± "
      << t.number(r, "clean_std") << " | " << std::setprecision(1)
      << t.number(r, "warmup_episodes_mean") << std::setprecision(3) << " | "
      << t.number(r, "diff_mean") << " |\n";
  }
  if (!data.baselines.empty()) {
    o << "\nBaselines (raw scores, sum of rewards per episode):\n\n"
      << "| task | expert clean mean | expert clean worst | expert disturbed mean | "
         "expert disturbed worst | zero action clean | zero action disturbed |\n"
      << "|---|---:|---:|---:|---:|---:|---:|\n";
    o << std::setprecision(2);
    for (const auto& task : data.tasks) {
      auto it = data.baselines.find(task);
      if (it == data.baselines.end()) continue;
      const Baseline& b = it->second;
      o << "| " << task << " | " << b.expert_clean_mean << " | " << b.expert_clean_min << " | "
        << b.expert_disturbed_mean << " | " << b.expert_disturbed_min << " | " << b.zero_clean_mean
        << " | " << b.zero_disturbed_mean << " |\n";
    }
  }
  return o.str();
}

}  // namespace cubedagger::study
