#include "cubedagger/session/teaching_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <cerrno>
#include <chrono>
#include <future>
#include <stdexcept>

namespace cubedagger::session {
namespace {

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = deadline_ns / 1000000000LL;
  ts.tv_nsec = deadline_ns % 1000000000LL;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool in_episode(Phase p) {
  return p == Phase::kTeaching || p == Phase::kPaused || p == Phase::kEvaluating;
}

}  // namespace

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kIdle:
      return "idle";
    case Phase::kTeaching:
      return "teaching";
    case Phase::kPaused:
      return "paused";
    case Phase::kEvaluating:
      return "evaluating";
    case Phase::kFinished:
      return "finished";
    case Phase::kFault:
      return "fault";
  }
  return "unknown";
}

const char* to_string(HoldReason r) {
  switch (r) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kStop:
      return "protective stop";
    case HoldReason::kPaused:
      return "paused";
    case HoldReason::kTeacherLost:
      return "teacher lost";
    case HoldReason::kNoState:
      return "no state";
    case HoldReason::kBadCommand:
      return "command not finite";
    case HoldReason::kFrameLate:
      return "camera frame late";
    case HoldReason::kRobotStateLate:
      return "robot state late";
  }
  return "unknown";
}

bool ObservationState::build(const VecF& observation, VecF& state, std::int64_t& camera_frame) {
  camera_frame = -1;
  if (observation.size() != dim_) return false;
  state = observation;
  return true;
}

TeachingLoop::TeachingLoop(SessionParts parts, EngineConfig engine, LoopConfig loop)
    : parts_(std::move(parts)),
      engine_config_(std::move(engine)),
      loop_config_(loop),
      timer_(loop.lockstep ? 0.0 : loop.rate_hz) {  // lockstep: unpaced, no rate to keep
  if (!parts_.environment) {
    throw std::invalid_argument("teaching session: no environment (choose a task or a robot)");
  }
  if (!parts_.teacher) {
    throw std::invalid_argument(
        "teaching session: no teacher (choose an input device or the simulated expert)");
  }
  if (!(loop_config_.rate_hz >= 0) || loop_config_.rate_hz > 2000) {
    throw std::invalid_argument(
        "teaching session: control rate " + std::to_string(loop_config_.rate_hz) +
        " Hz is out of range: use 1..2000 Hz, or 0 to run as fast as possible");
  }
  Environment& env = *parts_.environment;
  state_builder_ = parts_.state ? std::move(parts_.state)
                                : std::make_unique<ObservationState>(env.observation_dim());
  PolicyConfig& pc = engine_config_.policy;
  if (pc.state_dim == 0) pc.state_dim = state_builder_->state_dim();
  if (pc.action_dim == 0) pc.action_dim = env.action_dim();
  if (pc.state_dim != state_builder_->state_dim()) {
    throw std::invalid_argument("teaching session: the policy expects states of " +
                                std::to_string(pc.state_dim) + " dimensions but '" +
                                state_builder_->name() + "' builds " +
                                std::to_string(state_builder_->state_dim()));
  }
  if (pc.action_dim != env.action_dim()) {
    throw std::invalid_argument("teaching session: the policy has " +
                                std::to_string(pc.action_dim) + " action dimensions but '" +
                                env.name() + "' takes " + std::to_string(env.action_dim()));
  }
  engine_config_.control_period_s = env.control_period_s();
  engine_config_.training =
      loop_config_.lockstep ? TrainingMode::kSynchronous : TrainingMode::kBackground;
  episode_steps_ =
      loop_config_.episode_steps > 0 ? loop_config_.episode_steps : env.episode_steps();
  if (episode_steps_ <= 0) {
    throw std::invalid_argument("teaching session: episodes need at least one step (got " +
                                std::to_string(episode_steps_) + ")");
  }
  engine_ = std::make_unique<Engine>(engine_config_);
  observation_.setZero(env.observation_dim());
  state_.setZero(pc.state_dim);
  expert_.setZero(pc.action_dim);
  command_.setZero(pc.action_dim);
  zero_.setZero(pc.action_dim);
  hold_.setZero(pc.action_dim);
  if (parts_.task_name.empty()) parts_.task_name = env.name();
  // A first snapshot so that readers have something to draw before the loop runs.
  publish(zero_, 0);
}

TeachingLoop::~TeachingLoop() { stop(); }

void TeachingLoop::start() {
  if (running_.exchange(true)) return;
  quit_.store(false);
  parts_.teacher->start();
  if (parts_.camera) parts_.camera->start();
  state_builder_->start();
  thread_ = std::thread([this] { thread_main(); });
  waiter_ = std::thread([this] { waiter_main(); });
}

void TeachingLoop::stop() {
  if (!running_.load()) return;
  quit_.store(true);
  if (thread_.joinable()) thread_.join();
  if (waiter_.joinable()) waiter_.join();
  parts_.teacher->stop();
  state_builder_->stop();
  if (parts_.camera) parts_.camera->stop();
  engine_->wait_for_training();
  running_.store(false);
}

bool TeachingLoop::post(Command command) { return commands_.push(command); }

void TeachingLoop::set_step_sink(StepSink sink) {
  if (running_.load()) throw std::logic_error("TeachingLoop: set the step sink before start()");
  step_sink_ = std::move(sink);
}

void TeachingLoop::set_episode_sink(EpisodeSink sink) {
  if (running_.load()) throw std::logic_error("TeachingLoop: set the episode sink before start()");
  episode_sink_ = std::move(sink);
}

void TeachingLoop::set_result_sink(EpisodeSink sink) {
  if (running_.load()) throw std::logic_error("TeachingLoop: set the result sink before start()");
  result_sink_ = std::move(sink);
}

void TeachingLoop::set_episode_start_sink(EpisodeStartSink sink) {
  if (running_.load())
    throw std::logic_error("TeachingLoop: set the episode start sink before start()");
  episode_start_sink_ = std::move(sink);
}

void TeachingLoop::set_recording_status_source(RecordingStatusSource source) {
  if (running_.load())
    throw std::logic_error("TeachingLoop: set the recording status source before start()");
  recording_source_ = std::move(source);
}

devices::DeviceStatus TeachingLoop::recording_status(double flush_timeout_s) const {
  if (!recording_source_) return {devices::Health::kDisconnected, "not recording"};
  return recording_source_(flush_timeout_s);
}

void TeachingLoop::add_job(Job job) {
  std::lock_guard<std::mutex> lock(jobs_mutex_);
  jobs_.push_back(std::move(job));
  job_count_.fetch_add(1);
}

void TeachingLoop::run_between_episodes(std::function<void(Engine&)> job,
                                        std::function<void(const std::string&)> done) {
  add_job({std::move(job), std::move(done), true, false});
}

void TeachingLoop::run_when_training_idle(std::function<void(Engine&)> job,
                                          std::function<void(const std::string&)> done) {
  add_job({std::move(job), std::move(done), true, true});
}

void TeachingLoop::run_next_tick(std::function<void(Engine&)> job,
                                 std::function<void(const std::string&)> done) {
  add_job({std::move(job), std::move(done), false, false});
}

PolicyFile TeachingLoop::policy_file(double timeout_s) {
  if (!running_.load()) return engine_->policy_file();
  auto promise = std::make_shared<std::promise<PolicyFile>>();
  auto future = promise->get_future();
  run_next_tick([promise](Engine& e) { promise->set_value(e.policy_file()); },
                [promise](const std::string& error) {
                  if (!error.empty()) {
                    promise->set_exception(std::make_exception_ptr(std::runtime_error(error)));
                  }
                });
  if (future.wait_for(std::chrono::duration<double>(timeout_s)) != std::future_status::ready) {
    throw std::runtime_error("the control loop did not answer within " + std::to_string(timeout_s) +
                             " s: the policy was not copied");
  }
  return future.get();
}

bool TeachingLoop::wait_finished(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    const auto p = static_cast<Phase>(phase_public_.load());
    if (p == Phase::kFinished) return true;
    if (p == Phase::kFault) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

void TeachingLoop::waiter_main() {
  while (!quit_.load()) {
    const std::int64_t wanted = wait_requested_.load();
    if (wanted > wait_served_.load()) {
      engine_->wait_for_training();
      wait_served_.store(wanted);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
}

void TeachingLoop::thread_main() {
  const bool paced = loop_config_.rate_hz > 0 && !loop_config_.lockstep;
  // Real-time priority only for a paced loop: a free-running SCHED_FIFO thread would starve
  // the rest of the process (and the training thread) of its core.
  if (paced && loop_config_.realtime) {
    sched_param sp{};
    sp.sched_priority = loop_config_.realtime_priority;
    timer_.set_realtime(pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0);
  }
  const std::int64_t period_ns = paced ? static_cast<std::int64_t>(1e9 / loop_config_.rate_hz) : 0;
  std::int64_t deadline = now_ns();
  while (!quit_.load(std::memory_order_relaxed)) {
    if (paced) {
      sleep_until_ns(deadline);
    } else if (phase_ != Phase::kTeaching && phase_ != Phase::kEvaluating) {
      // Free running with nothing to step: do not spin a core while waiting for a command.
      sleep_until_ns(now_ns() + 1000000);
    }
    const std::int64_t wake = now_ns();
    tick(wake);
    const std::int64_t end = now_ns();
    bool overrun = false;
    double lateness_us = 0;
    if (paced) {
      lateness_us = double(wake - deadline) * 1e-3;
      deadline += period_ns;
      if (end > deadline) {
        // Missed one or more deadlines: skip them instead of bursting to catch up.
        overrun = true;
        deadline += ((end - deadline) / period_ns + 1) * period_ns;
      }
    }
    timer_.record(lateness_us, double(end - wake) * 1e-3, wake, overrun, training_now_);
  }
}

void TeachingLoop::handle(Command c) {
  // While the protective stop holds, nothing may give authority back to anyone.
  const bool stopped = stop_latched_.load(std::memory_order_acquire);
  if (stopped &&
      (c == Command::kStartEpisode || c == Command::kResume || c == Command::kEvaluate)) {
    refused_ = std::string(c == Command::kResume ? "resume" : "start") +
               " refused: the protective stop is latched (release it first)";
    return;
  }
  switch (c) {
    case Command::kStartEpisode:
      if (in_episode(phase_)) finish_episode(false);
      begin(false);
      break;
    case Command::kPause:
      if (phase_ == Phase::kTeaching || phase_ == Phase::kEvaluating) {
        paused_from_ = phase_;
        phase_ = Phase::kPaused;
        pause_reason_ = "paused by the operator";
        paused_by_teacher_ = false;
      }
      break;
    case Command::kResume:
      // A resume while the teacher is still absent pauses again at this tick, reason kept.
      if (phase_ == Phase::kPaused) {
        phase_ = paused_from_;
        pause_reason_.clear();
        paused_by_teacher_ = false;
      }
      break;
    case Command::kEndEpisode:
      if (in_episode(phase_)) finish_episode(false);
      break;
    case Command::kEvaluate:
      if (in_episode(phase_)) finish_episode(false);
      begin(true);
      break;
  }
}

void TeachingLoop::begin(bool evaluation) {
  pending_eval_ = false;
  pending_finish_ = false;
  std::int64_t& started = evaluation ? evaluations_started_ : teachings_started_;
  const std::uint64_t seed = loop_config_.episode_seed
                                 ? loop_config_.episode_seed(started, evaluation)
                                 : loop_config_.seed + std::uint64_t(episodes_started_);
  try {
    parts_.environment->reset(seed, observation_);
  } catch (const std::exception& e) {
    fault(std::string("reset failed: ") + e.what());
    return;
  }
  ++episodes_started_;
  ++started;
  env_live_ = true;
  episode_stopped_ = false;
  episode_held_ = episode_no_command_ = 0;
  episode_by_reason_.fill(0);
  pause_reason_.clear();
  paused_by_teacher_ = false;
  refused_.clear();
  parts_.teacher->reset();
  parts_.environment->hold_action(hold_);
  parts_.teacher->observe_command(hold_, true);
  state_builder_->reset();
  engine_->begin_episode();
  evaluation_ = evaluation;
  phase_ = evaluation ? Phase::kEvaluating : Phase::kTeaching;
  episode_step_ = 0;
  score_ = 0;
  episode_start_ns_ = now_ns();
  if (episode_start_sink_) episode_start_sink_(episodes_started_ - 1, evaluation);
  env_status_ = {devices::Health::kOk, ""};
}

void TeachingLoop::finish_episode(bool terminated) {
  EpisodeSummary s;
  s.episode = episodes_started_ - 1;
  s.evaluation = evaluation_;
  s.steps = episode_step_;
  s.score = score_;
  const EpisodeMetrics& m = engine_->episode_metrics();
  s.diff = m.diff();
  s.expert_share = m.expert_share();
  s.terminated = terminated;
  s.stopped = episode_stopped_;
  s.held_ticks = episode_held_;
  s.no_command_ticks = episode_no_command_;
  s.held_by_reason = episode_by_reason_;
  s.duration_s = double(now_ns() - episode_start_ns_) * 1e-9;
  if (!evaluation_) ++(s.stopped ? stopped_episodes_ : teaching_episodes_);
  // Background mode: this hands the epoch to the training thread and returns at once.
  if (!evaluation_ && episode_step_ > 0) engine_->end_episode();
  auto list = std::make_shared<std::vector<EpisodeSummary>>(*episodes_);
  list->push_back(s);
  episodes_ = std::move(list);
  if (episode_sink_) episode_sink_(s);
  if (result_sink_) result_sink_(s);
  phase_ = Phase::kIdle;
  pause_reason_.clear();
  paused_by_teacher_ = false;

  // Auto mode decides what comes next. A stopped episode does not count, and after the stop
  // nothing starts by itself, not even after its release: the operator starts the next episode
  // (auto mode then goes on from there).
  if (loop_config_.auto_episodes > 0 && !s.stopped) {
    if (!evaluation_) ++auto_done_;
    const bool eval_due = !evaluation_ && loop_config_.auto_evaluate_every > 0 &&
                          auto_done_ % loop_config_.auto_evaluate_every == 0;
    if (eval_due) {
      pending_eval_ = true;  // starts once the epoch of this episode is trained
    } else if (auto_done_ < loop_config_.auto_episodes) {
      begin(false);
    } else {
      pending_finish_ = true;
    }
    if (pending_eval_ || pending_finish_) wait_token_ = wait_requested_.fetch_add(1) + 1;
  }
}

void TeachingLoop::run_jobs() {
  std::unique_lock<std::mutex> lock(jobs_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // the GUI is adding one right now: next tick
  std::vector<Job> ready, later;
  // Asked once per tick, and only when a job needs it (it takes the engine's lock by try_lock).
  int idle = -1;
  const auto training_idle = [&] {
    if (idle < 0) idle = engine_->training_idle() ? 1 : 0;
    return idle == 1;
  };
  for (Job& j : jobs_) {
    if ((!j.idle_only || !in_episode(phase_)) && (!j.training_idle || training_idle())) {
      ready.push_back(std::move(j));
    } else {
      later.push_back(std::move(j));
    }
  }
  jobs_ = std::move(later);
  job_count_.store(static_cast<int>(jobs_.size()));
  lock.unlock();
  for (Job& j : ready) {
    std::string error;
    try {
      j.run(*engine_);
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (j.done) j.done(error);
  }
}

void TeachingLoop::fault(const std::string& message) {
  phase_ = Phase::kFault;
  env_live_ = false;
  env_status_ = {devices::Health::kFailed, parts_.task_name + ": " + message +
                                               " (start a new episode to reset, or a new session)"};
}

void TeachingLoop::tick(std::int64_t now) {
  ++ticks_;
  while (auto c = commands_.pop()) handle(*c);
  if (job_count_.load(std::memory_order_relaxed) > 0) run_jobs();

  if (phase_ == Phase::kIdle && (pending_eval_ || pending_finish_) &&
      !stop_latched_.load(std::memory_order_acquire)) {
    // Wait beside the loop for the epoch of the last episode before evaluating or finishing.
    const bool trained = wait_served_.load() >= wait_token_ || !running_.load();
    if (trained || !loop_config_.wait_for_last_epoch) {
      if (pending_eval_) {
        begin(true);
      } else {
        pending_finish_ = false;
        phase_ = Phase::kFinished;
      }
    }
  }

  // The protective stop: the running episode ends as stopped at the first tick that sees it.
  const bool stopped = stop_latched_.load(std::memory_order_acquire);
  if (stopped && !stop_seen_ && in_episode(phase_)) {
    episode_stopped_ = true;
    finish_episode(false);
  }
  stop_seen_ = stopped;
  // An evaluation that auto mode had queued does not start after a release either.
  if (stopped) pending_eval_ = false;

  bool stepped = false;
  double reward = 0;
  hold_reason_ = HoldReason::kNone;
  if (stopped) {
    // The robot holds where it is and the physics keeps running; nothing else happens.
    if (env_live_) {
      hold_command(HoldReason::kStop);
      step_environment(false, reward);
    } else {
      command_ = zero_;
    }
  } else if (phase_ == Phase::kPaused) {
    hold_command(paused_by_teacher_ ? HoldReason::kTeacherLost : HoldReason::kPaused);
    step_environment(false, reward);
  } else if (phase_ == Phase::kTeaching || phase_ == Phase::kEvaluating) {
    stepped = step_episode(reward);
  } else {
    command_ = zero_;
  }
  if (now - last_stats_ns_ > 250000000LL) {
    timing_ = timer_.stats();
    last_stats_ns_ = now;
  }
  publish(command_, reward);
  if (stepped && step_sink_) step_sink_(*last_record_, command_, reward);
}

bool TeachingLoop::step_episode(double& reward) {
  std::int64_t frame = -1;
  // Every input has a watchdog: a robot state or a camera frame older than its bound is no
  // state. No fresh command this tick: hold, count it, and keep the episode's clock running.
  if (parts_.robot_state_age_s) {
    const double age = parts_.robot_state_age_s();
    if (age > parts_.robot_state_max_age_s) {
      hold_command(HoldReason::kRobotStateLate);
      step_environment(true, reward);
      return false;
    }
  }
  if (!state_builder_->build(observation_, state_, frame)) {
    hold_command(state_builder_->late() ? HoldReason::kFrameLate : HoldReason::kNoState);
    step_environment(true, reward);
    return false;
  }
  const StepRecord* rec = evaluation_ ? agent_alone_step() : teacher_step();
  if (!rec) {
    // The teacher is gone (the episode is paused as a teacher lost): the agent never takes over.
    hold_command(HoldReason::kTeacherLost);
    step_environment(false, reward);
    return false;
  }
  last_record_ = rec;
  if (!rec->executed.allFinite()) {
    hold_command(HoldReason::kBadCommand);
    step_environment(true, reward);
    return false;
  }
  camera_frame_ = frame;
  command_ = rec->executed;
  step_environment(true, reward);
  return true;
}

const StepRecord* TeachingLoop::agent_alone_step() {
  // The agent drives alone only while the operator is there to watch and take over: a lost
  // operator pauses the run and the robot holds, as in teaching.
  if (!parts_.teacher->present()) {
    const devices::DeviceStatus ts = parts_.teacher->status();
    pause_teacher_lost(
        "teacher lost: " + (ts.message.empty() ? parts_.teacher->name() : ts.message) +
        " (the agent acts alone only while the operator is present)");
    return nullptr;
  }
  return &engine_->deploy_step(state_.data());
}

const StepRecord* TeachingLoop::teacher_step() {
  bool gate = false, acted = false;
  try {
    acted = parts_.teacher->act(observation_, expert_, gate);
  } catch (const std::exception& e) {
    // A teacher that throws (a simulated teacher's physics, a device driver) is a teacher lost,
    // never a crash of the loop that commands the robot.
    pause_teacher_lost("teacher failed: " + parts_.teacher->name() + ": " + e.what());
    return nullptr;
  }
  if (acted && !expert_.allFinite()) {
    // Not an action: the engine would let the agent act alone on it.
    pause_teacher_lost("teacher lost: " + parts_.teacher->name() +
                       " gave a non-finite action (NaN or Inf): check the device or the teacher, "
                       "then resume");
    return nullptr;
  }
  if (acted) return &engine_->step(state_.data(), expert_.data(), gate, true);
  const devices::DeviceStatus ts = parts_.teacher->status();
  pause_teacher_lost("teacher lost: " + (ts.message.empty() ? parts_.teacher->name() : ts.message));
  return nullptr;
}

void TeachingLoop::pause_teacher_lost(std::string reason) {
  // The episode pauses, the robot holds, nothing is recorded; resuming is the operator's act.
  paused_by_teacher_ = true;
  paused_from_ = evaluation_ ? Phase::kEvaluating : Phase::kTeaching;
  phase_ = Phase::kPaused;
  pause_reason_ = std::move(reason);
}

void TeachingLoop::hold_command(HoldReason why) {
  hold_reason_ = why;
  parts_.environment->hold_action(hold_);
  command_ = hold_;
  ++session_held_;
  if (in_episode(phase_) || why == HoldReason::kTeacherLost) {
    ++episode_held_;
    ++episode_by_reason_[static_cast<std::size_t>(why)];
  }
  if (why == HoldReason::kNoState || why == HoldReason::kBadCommand ||
      why == HoldReason::kFrameLate || why == HoldReason::kRobotStateLate) {
    ++session_no_command_;
    ++episode_no_command_;
  }
}

void TeachingLoop::step_environment(bool counts_as_episode_step, double& reward) {
  const bool episode = in_episode(phase_);
  try {
    // A hold reaches the robot as a hold, the protective stop as a stop (never as a command).
    const Environment::StepResult r =
        hold_reason_ == HoldReason::kNone
            ? parts_.environment->step(command_, observation_)
            : parts_.environment->hold(
                  hold_reason_ == HoldReason::kStop ? HoldKind::kStop : HoldKind::kHold, command_,
                  observation_);
    parts_.teacher->observe_command(command_, hold_reason_ != HoldReason::kNone);
    if (!episode) return;  // holding after the episode ended (protective stop)
    reward = r.reward;
    score_ += reward;
    if (counts_as_episode_step) ++episode_step_;
    if (r.terminated || episode_step_ >= episode_steps_) finish_episode(r.terminated);
  } catch (const std::exception& e) {
    fault(e.what());
  }
}

void TeachingLoop::publish(const Vec& command, double reward) {
  auto s = std::make_shared<Snapshot>();
  s->tick = ticks_;
  s->phase = phase_;
  // What this tick acted on, not the latch's newest value: a stop pressed during the tick shows
  // with the hold it brings, one tick later, never beside a tick that still stepped.
  s->protective_stop = stop_seen_;
  s->hold = hold_reason_;
  s->pause_reason = phase_ == Phase::kPaused ? pause_reason_ : std::string();
  s->refused = refused_;
  s->episode_held_ticks = episode_held_;
  s->episode_no_command_ticks = episode_no_command_;
  s->episode_held_by_reason = episode_by_reason_;
  s->session_held_ticks = session_held_;
  s->session_no_command_ticks = session_no_command_;
  s->teaching_episodes = teaching_episodes_;
  s->stopped_episodes = stopped_episodes_;
  if (last_record_) {
    s->has_record = true;
    s->record = *last_record_;
  }
  s->command = command;
  s->reward = reward;
  s->episode_score = score_;
  s->episode_diff = engine_->episode_metrics().diff();
  s->episode_expert_share = engine_->episode_metrics().expert_share();
  s->episode = episodes_started_ - (in_episode(phase_) ? 1 : 0);
  s->episode_step = episode_step_;
  s->episode_steps = episode_steps_;
  s->task = parts_.task_name;
  s->method = engine_config_.method.name;
  s->teacher = parts_.teacher->name();
  s->teacher_status = parts_.teacher->status();
  if (auto in = parts_.teacher->input()) {
    s->has_input = true;
    s->input = *in;
  }
  if (parts_.scene_probe) parts_.scene_probe(s->scene);
  s->environment_status = env_status_;
  if (parts_.environment_status && env_status_.health != devices::Health::kFailed)
    s->environment_status = parts_.environment_status();
  s->state_status = state_builder_->status();
  if (parts_.camera) {
    s->has_camera = true;
    s->camera_status = parts_.camera->status();
    s->camera_fps = parts_.camera->fps();
  }
  // The training progress and the dataset size take the engine's locks, which its training
  // thread also holds: read them four times a second, not at every tick, so that the loop
  // rarely meets a lock held by a thread of lower priority.
  const bool stepping = phase_ == Phase::kTeaching || phase_ == Phase::kEvaluating;
  if (!stepping || ticks_ - last_progress_tick_ >= progress_every_) {
    progress_ = engine_->training_progress();
    dataset_rows_ = engine_->dataset().size();
    last_progress_tick_ = ticks_;
    if (recording_source_) recording_status_ = recording_source_(0.0);
  }
  s->recording_status = recording_status_;
  s->training = progress_;
  training_now_ = progress_.running;
  s->dataset_rows = dataset_rows_;
  s->timing = timing_;
  s->episodes = episodes_;
  phase_public_.store(static_cast<int>(phase_), std::memory_order_release);
  snapshots_.publish(std::move(s));
}

}  // namespace cubedagger::session
