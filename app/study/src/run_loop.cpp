#include "cubedagger/study/run_loop.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cubedagger/file_io.hpp"
#include "cubedagger/presets.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/record/json.hpp"
#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/record/session_tools.hpp"
#include "cubedagger/rules.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/sim/disturbance.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "cubedagger/study/interrupt.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// Sub-stream identifiers for Rng::derive.
constexpr std::uint64_t kTrainStream = 0x7472'6169'6e00ULL;    // "train"
constexpr std::uint64_t kEvalStream = 0x6576'616c'0000ULL;     // "eval"
constexpr std::uint64_t kDisturbStream = 0x6469'7374'0000ULL;  // "dist"

}  // namespace

std::vector<std::string> metrics_header() {
  return {"episode", "steps",  "score",       "diff",         "expert_share", "collect_s",
          "train_s", "wall_s", "steps_per_s", "dataset_rows", "agent_diff"};
}

std::vector<std::string> eval_header() {
  return {"episode", "disturbed",         "env_seed",    "steps",
          "score",   "disturbed_entries", "expert_diff", "action_change"};
}

std::vector<std::string> to_cells(const EpisodeRow& r) {
  return {std::to_string(r.episode),
          std::to_string(r.steps),
          fmt(r.score),
          fmt(r.diff),
          fmt(r.expert_share),
          fmt(r.collect_s),
          fmt(r.train_s),
          fmt(r.wall_s),
          fmt(r.steps_per_s),
          std::to_string(r.dataset_rows),
          fmt(r.agent_diff)};
}

std::vector<std::string> to_cells(const EvalRow& r) {
  return {std::to_string(r.episode),
          r.disturbed ? "1" : "0",
          std::to_string(r.env_seed),
          std::to_string(r.steps),
          fmt(r.score),
          std::to_string(r.disturbed_entries),
          fmt(r.expert_diff),
          fmt(r.action_change)};
}

std::uint64_t training_env_seed(std::uint64_t seed, int episode) {
  return Rng::derive(Rng::derive(seed, kTrainStream), static_cast<std::uint64_t>(episode));
}

std::uint64_t evaluation_env_seed(std::uint64_t seed, int episode, bool disturbed) {
  // The clean and the disturbed evaluation start from the same initial states so that the
  // difference between them is the disturbance alone.
  (void)disturbed;
  return Rng::derive(Rng::derive(seed, kEvalStream), static_cast<std::uint64_t>(episode));
}

void validate_task(const std::string& task) {
  const auto names = sim::task_names();
  for (const auto& n : names) {
    if (n == task) return;
  }
  throw std::invalid_argument("unknown task '" + task + "' (known tasks: " + join(names) + ")");
}

void validate_method(const std::string& method) {
  const auto names = MethodConfig::names();
  for (const auto& n : names) {
    if (n == method) return;
  }
  throw std::invalid_argument("unknown method '" + method + "' (known methods: " + join(names) +
                              ")");
}

void Departures::apply(EngineConfig& config) const {
  if (!deployment.empty()) config.method.deployment = deployment_from(deployment);
  config.method.gate_norm = gate_norm_from(gate_norm);
  if (!(multiplier_lr_scale > 0) || !std::isfinite(multiplier_lr_scale))
    throw std::invalid_argument("the multiplier's learning-rate scale must be a positive number");
  config.multiplier_lr_scale = multiplier_lr_scale;
  if (!(normalization_floor > 0) || !std::isfinite(normalization_floor))
    throw std::invalid_argument("the normalisation's std floor must be a positive number");
  config.normalization = normalization;
  config.normalization_std_floor = normalization_floor;
}

std::vector<std::string> Departures::args() const {
  std::vector<std::string> out;
  const Departures defaults;
  if (!deployment.empty()) out.insert(out.end(), {"--deploy", deployment});
  if (gate_norm != to_string(GateNorm::kEnsembleDAgger))
    out.insert(out.end(), {"--gate-norm", gate_norm});
  if (multiplier_lr_scale != defaults.multiplier_lr_scale)
    out.insert(out.end(), {"--multiplier-lr-scale", fmt(multiplier_lr_scale)});
  if (disturbance != sim::DisturbanceMode::kReplace)
    out.insert(out.end(), {"--disturbance", to_string(disturbance)});
  if (normalization != defaults.normalization)
    out.insert(out.end(), {"--normalization", to_string(normalization)});
  if (normalization_floor != defaults.normalization_floor)
    out.insert(out.end(), {"--normalization-floor", fmt(normalization_floor)});
  return out;
}

void Departures::add_json_members(nlohmann::json& j) const {
  j["deployment"] = deployment.empty() ? "method" : deployment;
  j["gate_norm"] = gate_norm;
  j["multiplier_lr_scale"] = record::json_value(multiplier_lr_scale);
  j["disturbance"] = to_string(disturbance);
  j["normalization"] = to_string(normalization);
  j["normalization_floor"] = record::json_value(normalization_floor);
}

EngineConfig simulation_engine_config(const Environment& env, const std::string& method,
                                      std::uint64_t seed, const Departures& departures) {
  EngineConfig config;
  config.policy = PolicyConfig::simulation(env.observation_dim(), env.action_dim());
  config.method = MethodConfig::by_name(method);
  learning_preset(LearningPreset::kSimulationStudy).apply(config);
  config.control_period_s = env.control_period_s();
  config.training = TrainingMode::kSynchronous;
  config.seed = seed;
  departures.apply(config);
  return config;
}

std::vector<EvalRow> evaluate(Environment& env, Actor actor, Engine* engine, Expert* expert,
                              std::uint64_t seed, int episodes, int max_steps, bool clean,
                              bool disturbed, const std::function<void(const EvalRow&)>& on_eval,
                              sim::DisturbanceMode disturbance) {
  if (actor == Actor::kPolicy && !engine) throw std::logic_error("evaluate: no engine");
  if (actor == Actor::kExpert && !expert) throw std::logic_error("evaluate: no expert");
  std::vector<EvalRow> rows;
  VecF obs(env.observation_dim());
  Vec action = Vec::Zero(env.action_dim());
  Vec label = Vec::Zero(env.action_dim());
  const bool labelled = actor == Actor::kPolicy && expert != nullptr;
  const int steps_cap =
      max_steps > 0 ? std::min(max_steps, env.episode_steps()) : env.episode_steps();
  for (int variant = 0; variant < 2; ++variant) {
    const bool dist = variant == 1;
    if ((dist && !disturbed) || (!dist && !clean)) continue;
    Rng disturb_rng(Rng::derive(seed, kDisturbStream));
    for (int e = 0; e < episodes; ++e) {
      EvalRow row;
      row.episode = e;
      row.disturbed = dist;
      row.env_seed = evaluation_env_seed(seed, e, dist);
      env.reset(row.env_seed, obs);
      if (expert) expert->reset();
      if (engine) engine->begin_episode();
      double label_diff = 0, change = 0;
      Vec previous = Vec::Zero(env.action_dim());
      for (int t = 0; t < steps_cap; ++t) {
        switch (actor) {
          case Actor::kPolicy:
            action = engine->deploy_step(obs.data()).executed;
            if (labelled) {
              expert->act(obs, label);
              label_diff += (action - label).cwiseAbs().mean();
            }
            break;
          case Actor::kExpert:
            expert->act(obs, action);
            break;
          case Actor::kZero:
            action.setZero();
            break;
        }
        if (t > 0) change += (action - previous).cwiseAbs().mean();
        previous = action;
        if (dist)
          row.disturbed_entries += sim::apply_disturbance(env, action, disturb_rng, disturbance);
        const auto result = env.step(action, obs);
        row.score += result.reward;
        ++row.steps;
        if (result.terminated) break;
      }
      if (labelled && row.steps > 0) row.expert_diff = label_diff / row.steps;
      if (row.steps > 1) row.action_change = change / (row.steps - 1);
      rows.push_back(row);
      if (on_eval) on_eval(row);
    }
  }
  return rows;
}

RecordedRun read_recorded_run(const std::string& session_path) {
  record::SessionStore store(session_path, record::OpenMode::kReadOnly);
  const EngineConfig config = record::session_engine_config(store);
  RecordedRun run;
  run.seed = config.seed;
  run.normalization = config.normalization;
  run.normalization_floor = config.normalization_std_floor;
  run.gate_norm = to_string(config.method.gate_norm);
  run.multiplier_lr_scale = config.multiplier_lr_scale;
  run.next_episode = store.next_episode();
  const auto episodes = store.episodes();
  for (auto it = episodes.rbegin(); it != episodes.rend(); ++it) {
    if (it->mode == "teach" && !it->params_json.empty() && it->params_json != "{}") {
      run.task = it->task;
      run.method = it->method;
      break;
    }
  }
  try {
    if (!run.method.empty() &&
        MethodConfig::by_name(run.method).deployment != config.method.deployment)
      run.deployment = to_string(config.method.deployment);
  } catch (const std::invalid_argument&) {
    run.deployment = to_string(config.method.deployment);  // a method this build does not know
  }
  return run;
}

namespace {

/// The recorder's state as one line: its message and what it lost.
std::string recorder_problem(const record::Recorder& rec) {
  const record::RecorderStatus st = rec.status();
  if (st.ok && st.dropped == 0 && st.rejected == 0 && st.pending() == 0) return "";
  std::ostringstream msg;
  msg << "recording to '" << rec.path() << "' is incomplete: "
      << (st.message.empty() ? std::string("steps were not written") : st.message) << " ("
      << st.written << " of " << st.pushed << " steps written, " << st.dropped << " dropped, "
      << st.rejected << " rejected, " << st.pending() << " still waiting)";
  return msg.str();
}

/// Check that the session in `path` can be continued by `options` on `env`, and build its
/// engine. Throws std::invalid_argument naming what differs.
std::unique_ptr<Engine> engine_for_resume(const RunOptions& options, const Environment& env) {
  const RecordedRun recorded = read_recorded_run(options.record_path);
  const std::string where = "cannot resume '" + options.record_path + "': ";
  if (recorded.task != options.task)
    throw std::invalid_argument(where + "the session was recorded on task '" + recorded.task +
                                "', not '" + options.task + "' (omit --task to use the session's)");
  if (recorded.method != options.method)
    throw std::invalid_argument(where + "the session was recorded with method '" + recorded.method +
                                "', not '" + options.method +
                                "' (omit --method to use the session's)");
  if (recorded.seed != options.seed)
    throw std::invalid_argument(
        where + "the session was recorded with seed " + std::to_string(recorded.seed) + ", not " +
        std::to_string(options.seed) + " (omit --seed to use the session's)");
  if (recorded.next_episode >= options.episodes)
    throw std::invalid_argument(where + "the session already holds " +
                                std::to_string(recorded.next_episode) +
                                " episodes; give --episodes more than that to continue it");
  EngineConfig config;
  {
    record::SessionStore store(options.record_path, record::OpenMode::kReadOnly);
    config = record::session_engine_config(store);
  }
  if (config.policy.state_dim != env.observation_dim() ||
      config.policy.action_dim != env.action_dim()) {
    std::ostringstream msg;
    msg << where << "its policy takes " << config.policy.state_dim << " state and "
        << config.policy.action_dim << " action dimensions, but task '" << options.task << "' has "
        << env.observation_dim() << " and " << env.action_dim()
        << " (was it recorded with another --model?)";
    throw std::invalid_argument(msg.str());
  }
  config.training = TrainingMode::kSynchronous;  // the command line's runs are reproducible
  return std::make_unique<Engine>(config);
}

/// Refuse to start a new recording in a file that already holds episodes (their indices would
/// collide with the new run's).
void check_new_recording(const std::string& path) {
  if (!fs::exists(path)) return;
  record::SessionStore store(path, record::OpenMode::kReadOnly);
  const std::int64_t n = store.next_episode();
  if (n > 0)
    throw std::invalid_argument("session file '" + path + "' already holds " + std::to_string(n) +
                                " episodes; continue it with --resume " + path +
                                ", or record to a new file");
}

// One learning run on a simulated task: its engine (new, or continuing a recorded session), its
// recording, the training episodes and the evaluation of the trained policy.
class LearningRun {
 public:
  explicit LearningRun(const RunOptions& options)
      : options_(options),
        t_start_(Clock::now()),
        env_(sim::make_task(options.task, options.model_path)),
        expert_(sim::make_expert(options.task)),
        should_stop_(options.should_stop ? options.should_stop : [] { return interrupted(); }) {
    open_engine();
    result_.observation_dim = env_->observation_dim();
    result_.action_dim = env_->action_dim();
    steps_cap_ = options.max_steps > 0 ? std::min(options.max_steps, env_->episode_steps())
                                       : env_->episode_steps();
    if (!options.record_path.empty()) open_recorder();
  }

  RunResult run(const std::function<void(const EpisodeRow&)>& on_episode,
                const std::function<void(const EvalRow&)>& on_eval) {
    obs_.resize(env_->observation_dim());
    expert_action_ = Vec::Zero(env_->action_dim());
    for (int e = result_.first_episode; e < options_.episodes; ++e) {
      result_.episodes.push_back(train_episode(e));
      if (on_episode) on_episode(result_.episodes.back());
    }
    if (rec_) close_recorder();
    result_.evaluation = evaluate(
        *env_, Actor::kPolicy, engine_.get(), expert_.get(), options_.seed, options_.eval_episodes,
        options_.max_steps, true, true,
        [&](const EvalRow& r) {
          if (on_eval) on_eval(r);
          if (should_stop_())
            throw Interrupted(
                interrupt_signal_name() + " during the evaluation; the run did not finish" +
                (options_.record_path.empty() ? std::string()
                                              : session_note("every training episode")));
        },
        options_.departures.disturbance);
    result_.policy = engine_->policy_file();
    result_.total_wall_s = seconds_since(t_start_);
    return std::move(result_);
  }

 private:
  void open_engine() {
    if (options_.resume) {
      engine_ = engine_for_resume(options_, *env_);
      const record::ResumeResult resumed = record::resume_session(options_.record_path, *engine_);
      result_.resume_message = resumed.message;
      result_.first_episode = static_cast<int>(resumed.next_episode);
    } else {
      if (!options_.record_path.empty()) check_new_recording(options_.record_path);
      engine_ = std::make_unique<Engine>(
          simulation_engine_config(*env_, options_.method, options_.seed, options_.departures));
    }
  }

  // The recorder's ring holds a whole episode, and every episode's end waits until it is on
  // disk: a simulation runs far faster than real time, and must not outrun the disk and drop
  // steps.
  void open_recorder() {
    record::RecorderConfig rc;
    rc.state_dim = engine_->state_dim();
    rc.action_dim = engine_->action_dim();
    rc.heads = engine_->heads();
    rc.capacity = std::max<std::size_t>(rc.capacity, static_cast<std::size_t>(steps_cap_) + 64);
    rc.give_up_after_s = options_.record_give_up_s;
    rec_ = std::make_unique<record::Recorder>(options_.record_path, rc);
    if (rec_->first_free_episode() != result_.first_episode) {
      throw std::runtime_error(
          "session file '" + options_.record_path + "' changed while opening (" +
          std::to_string(rec_->first_free_episode()) + " episodes instead of " +
          std::to_string(result_.first_episode) + "); try again");
    }
  }

  void close_recorder() {
    rec_->close(options_.record_give_up_s + 2);
    result_.record_problem = recorder_problem(*rec_);
    std::ostringstream summary;
    summary << "recorded " << result_.episodes.size() << " episodes (" << recorded_steps_
            << " steps, " << rec_->status().written << " written) to " << options_.record_path;
    result_.record_summary = summary.str();
    rec_.reset();
  }

  // The recording's end (continue it with --resume), for the messages below.
  std::string session_note(const std::string& what) const {
    std::ostringstream msg;
    msg << "\n  The session '" << options_.record_path << "' keeps what was committed (" << what
        << "); once the cause is fixed, continue it with: cubedagger run --resume "
        << options_.record_path << " --episodes " << options_.episodes << " --out DIR";
    return msg.str();
  }

  // Stop at a signal: close the recording (the episode marked interrupted) within a second.
  void stop_if_asked(int episode, double score) {
    if (!should_stop_()) return;
    std::ostringstream msg;
    msg << (interrupt_signal_name().empty() ? std::string("stop requested")
                                            : interrupt_signal_name())
        << " in training episode " << episode << "; the run did not finish";
    if (rec_) {
      rec_->end_episode(episode, "interrupted", score);
      rec_->close(0.5);
      msg << session_note("episode " + std::to_string(episode) + " marked interrupted");
      const std::string problem = recorder_problem(*rec_);
      if (!problem.empty()) msg << "\n  " << problem;
    }
    throw Interrupted(msg.str());
  }

  // After each episode: wait (bounded, in slices that watch for a signal) until it is on disk.
  // A recording that stopped ends the run: training on without recording would lose the data.
  void check_recorder(int episode, double score) {
    // A disk that hangs without failing (no commit for 30 s) counts as failed too.
    std::uint64_t written = rec_->status().written;
    auto deadline = Clock::now() + std::chrono::seconds(30);
    while (!rec_->flush(0.05) && !rec_->status().stopped && Clock::now() < deadline) {
      stop_if_asked(episode, score);
      if (rec_->status().written != written) {
        written = rec_->status().written;
        deadline = Clock::now() + std::chrono::seconds(30);
      }
    }
    const record::RecorderStatus st = rec_->status();
    if (st.stopped || !rec_->flush(0)) {
      const std::string problem = recorder_problem(*rec_);
      rec_->close(0.5);
      throw std::runtime_error(problem + session_note(std::to_string(st.written) + " steps"));
    }
    const std::string problem = recorder_problem(*rec_);
    if (!problem.empty() && problem != last_warning_ && options_.on_warning)
      options_.on_warning(problem);
    last_warning_ = problem;
  }

  // The simulation threw in training episode e, step t: the recording keeps what it has (this
  // episode marked aborted), and the run ends with a message naming the run.
  [[noreturn]] void simulation_failed(int e, int t, const StepRecord& step_rec, double score,
                                      const std::exception& ex) {
    std::ostringstream msg;
    msg << "simulation failed in training episode " << e << ", step " << t << " (task "
        << options_.task << ", method " << options_.method << ", seed " << options_.seed
        << "): " << ex.what();
    if (rec_) {
      // The step entered the engine's dataset: keep the file's dataset equal to it.
      rec_->push(step_rec, 0.0, true);
      rec_->end_episode(e, "aborted", score);
      rec_->close(10.0);
      msg << "\n  The session '" << options_.record_path << "' keeps the episodes recorded "
          << "so far (this one marked aborted).";
      const std::string problem = recorder_problem(*rec_);
      if (!problem.empty()) msg << "\n  " << problem;
    }
    throw std::runtime_error(msg.str());
  }

  // Training episode e with the expert teaching, then the training after it.
  EpisodeRow train_episode(int e) {
    Engine& engine = *engine_;
    const bool hg = engine.config().method.rule == RuleKind::kGated;
    EpisodeRow row;
    row.episode = e;
    env_->reset(training_env_seed(options_.seed, e), obs_);
    expert_->reset();
    engine.begin_episode();
    if (rec_)
      rec_->begin_episode(record::episode_info(engine.episode(), options_.task, engine.config()));
    bool gate = false;
    bool terminated = false;
    double agent_diff = 0;
    const auto t0 = Clock::now();
    for (int t = 0; t < steps_cap_; ++t) {
      stop_if_asked(e, row.score);
      expert_->act(obs_, expert_action_);
      const StepRecord& step_rec = engine.step(obs_.data(), expert_action_.data(), gate);
      agent_diff += (step_rec.agent_action - step_rec.expert_action).cwiseAbs().mean();
      if (hg) {
        gate = (step_rec.agent_action - step_rec.expert_action).cwiseAbs().maxCoeff() >
               options_.hg_threshold;
      }
      Environment::StepResult r;
      try {
        r = env_->step(step_rec.executed, obs_);
      } catch (const std::exception& ex) {
        simulation_failed(e, t, step_rec, row.score, ex);
      }
      if (rec_) rec_->push(step_rec, r.reward, true);
      ++recorded_steps_;
      row.score += r.reward;
      ++row.steps;
      if (r.terminated) {
        terminated = true;
        break;
      }
    }
    row.collect_s = seconds_since(t0);
    row.diff = engine.episode_metrics().diff();
    row.expert_share = engine.episode_metrics().expert_share();
    row.agent_diff = row.steps > 0 ? agent_diff / row.steps : 0.0;
    const auto t1 = Clock::now();
    engine.end_episode();
    row.train_s = seconds_since(t1);
    row.wall_s = row.collect_s + row.train_s;
    row.steps_per_s = row.collect_s > 0 ? row.steps / row.collect_s : 0.0;
    row.dataset_rows = static_cast<std::int64_t>(engine.dataset().size());
    if (rec_) {
      rec_->end_episode(e, terminated ? "failure" : "truncated", row.score);
      rec_->save_policy(engine.policy_file(), engine.episode(),
                        engine.training_progress().policy_version);
      check_recorder(e, row.score);
    }
    return row;
  }

  const RunOptions& options_;
  const Clock::time_point t_start_;
  std::unique_ptr<Environment> env_;
  std::unique_ptr<Expert> expert_;
  const std::function<bool()> should_stop_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<record::Recorder> rec_;
  RunResult result_;
  int steps_cap_ = 0;
  VecF obs_;
  Vec expert_action_;
  std::int64_t recorded_steps_ = 0;
  std::string last_warning_;
};

}  // namespace

RunResult run_learning(const RunOptions& options,
                       const std::function<void(const EpisodeRow&)>& on_episode,
                       const std::function<void(const EvalRow&)>& on_eval) {
  validate_task(options.task);
  validate_method(options.method);
  if (options.resume && options.record_path.empty())
    throw std::invalid_argument("resume needs the session file to continue (record_path)");
  return LearningRun(options).run(on_episode, on_eval);
}

std::unique_ptr<Engine> engine_for_policy(const PolicyFile& file, const Environment& env,
                                          const std::string& origin, const Departures& departures) {
  const PolicyConfig& pc = file.policy.config();
  if (pc.state_dim != env.observation_dim() || pc.action_dim != env.action_dim()) {
    std::ostringstream msg;
    msg << origin << ": the policy takes " << pc.state_dim << " state and " << pc.action_dim
        << " action dimensions, but task '" << env.name() << "' has " << env.observation_dim()
        << " and " << env.action_dim() << " (was it trained on another task?)";
    throw std::runtime_error(msg.str());
  }
  EngineConfig config;
  config.policy = pc;
  std::string method = file.method;
  bool known = false;
  for (const auto& n : MethodConfig::names()) known = known || n == method;
  config.method = MethodConfig::by_name(known ? method : "C3");
  if (!departures.deployment.empty())
    config.method.deployment = deployment_from(departures.deployment);
  config.control_period_s = env.control_period_s();
  config.training = TrainingMode::kSynchronous;
  auto engine = std::make_unique<Engine>(config);
  engine->load_policy(file);
  return engine;
}

bool run_is_done(const fs::path& dir) { return fs::exists(dir / kDoneMarker); }

void write_run_dir(const fs::path& out, const RunOptions& options, const RunResult& result,
                   bool overwrite) {
  if (fs::exists(out) && !overwrite) {
    throw std::runtime_error(out.string() +
                             " already exists; choose another --out or pass --force to replace it");
  }
  fs::path parent = out.parent_path();
  if (parent.empty()) parent = ".";
  const fs::path tmp = parent / (out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  try {
    fs::create_directories(parent);
    fs::remove_all(tmp);
    fs::create_directories(tmp);
  } catch (const fs::filesystem_error& e) {
    throw std::runtime_error("cannot create the run folder '" + out.string() + "' (" +
                             e.code().message() +
                             "): " + write_failure_advice(e.code().value(), parent.string()) + ".");
  }
  try {
    Table metrics(metrics_header());
    for (const auto& r : result.episodes) metrics.add_row(to_cells(r));
    write_text_atomic(tmp / "metrics.csv", metrics.to_csv());
    Table eval(eval_header());
    for (const auto& r : result.evaluation) eval.add_row(to_cells(r));
    write_text_atomic(tmp / "eval.csv", eval.to_csv());
    save_policy_file((tmp / "policy.cdp").string(), result.policy);
    double steps = 0, collect = 0;
    for (const auto& r : result.episodes) {
      steps += r.steps;
      collect += r.collect_s;
    }
    record::Json run = {
        {"task", options.task},
        {"method", options.method},
        {"seed", options.seed},
        {"episodes", options.episodes},
        {"max_steps", options.max_steps},
        {"eval_episodes", options.eval_episodes},
        {"hg_threshold", record::json_value(options.hg_threshold)},
        {"observation_dim", result.observation_dim},
        {"action_dim", result.action_dim},
        {"wall_s", record::json_value(result.total_wall_s)},
        {"collect_steps_per_s", record::json_value(collect > 0 ? steps / collect : 0.0)},
        {"version", CUBEDAGGER_VERSION}};
    options.departures.add_json_members(run);
    write_text_atomic(tmp / "run.json", record::json_dump(run, 2));
    write_text_atomic(tmp / kDoneMarker, "finished\n");
    if (fs::exists(out)) fs::remove_all(out);
    fs::rename(tmp, out);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace cubedagger::study
