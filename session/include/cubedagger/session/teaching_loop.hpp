#pragma once
// The real-time teaching loop: a thread at a fixed rate that, each tick, reads the teacher's
// latest input, builds the state, calls Engine::step, applies the protective stop, sends the
// command to the environment (simulated task or robot), and publishes a snapshot that the GUI
// polls. It never blocks on a device, on the GUI or on training (the engine trains in the
// background on its own thread). Episode control arrives through a lock-free command queue.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/devices/camera.hpp"
#include "cubedagger/devices/status.hpp"
#include "cubedagger/engine.hpp"
#include "cubedagger/environment.hpp"
#include "cubedagger/session/loop_timing.hpp"
#include "cubedagger/session/mailbox.hpp"
#include "cubedagger/session/teacher.hpp"

namespace cubedagger::session {

/// Turns what the environment observes (and, for a robot, the newest camera frame) into the
/// engine's state. The default passes the observation through.
class StateBuilder {
 public:
  virtual ~StateBuilder() = default;
  virtual std::string name() const = 0;
  virtual int state_dim() const = 0;
  /// Fill `state` (state_dim() floats). `camera_frame` receives the index of the frame used (-1
  /// if none). Returns false when no state can be built yet (no frame, a late one): the tick then
  /// holds the robot (Environment::hold_action) and is counted. Never blocks.
  virtual bool build(const VecF& observation, VecF& state, std::int64_t& camera_frame) = 0;
  virtual devices::DeviceStatus status() const { return {devices::Health::kOk, ""}; }
  /// True when the last build() returned false because its newest input was older than the
  /// builder's bound (a stalled camera): the tick holds with HoldReason::kFrameLate.
  virtual bool late() const { return false; }
  /// Start and stop a worker of its own (the loop calls these in its start() and stop()).
  virtual void start() {}
  virtual void stop() {}
  /// A new episode begins (state with memory, such as a reservoir, starts over).
  virtual void reset() {}
};

/// The environment's observation is the state (simulated tasks).
class ObservationState final : public StateBuilder {
 public:
  explicit ObservationState(int dim) : dim_(dim) {}
  std::string name() const override { return "observation"; }
  int state_dim() const override { return dim_; }
  bool build(const VecF& observation, VecF& state, std::int64_t& camera_frame) override;

 private:
  int dim_;
};

enum class Phase : std::uint8_t {
  kIdle = 0,        ///< between episodes
  kTeaching = 1,    ///< an episode with the teacher, recorded and trained on at its end
  kPaused = 2,      ///< an episode on hold: the robot holds (physics runs), nobody has authority,
                    ///< nothing is recorded; Snapshot::pause_reason says why
  kEvaluating = 3,  ///< the agent alone (deployment), nothing recorded
  kFinished = 4,    ///< the configured number of episodes ran (auto mode)
  kFault = 5,       ///< the environment failed; see Snapshot::environment_status
};
const char* to_string(Phase p);

/// Why a tick sent the hold action (Environment::hold_action) instead of a command.
enum class HoldReason : std::uint8_t {
  kNone = 0,            ///< the tick sent a fresh command
  kStop = 1,            ///< the protective stop is latched
  kPaused = 2,          ///< the operator paused the episode
  kTeacherLost = 3,     ///< the teacher gave no action (device lost, daemon silent, deadman)
  kNoState = 4,         ///< no state could be built (no camera frame yet, a late one)
  kBadCommand = 5,      ///< the command was not finite
  kFrameLate = 6,       ///< the state's camera frame was older than its bound (StateBuilder::late)
  kRobotStateLate = 7,  ///< the robot's measured state was older than its bound
};
inline constexpr int kHoldReasons = 8;
const char* to_string(HoldReason r);

/// One finished episode, as the metrics plots show it.
struct EpisodeSummary {
  std::int64_t episode = 0;
  bool evaluation = false;  ///< the agent acted alone
  std::int64_t steps = 0;
  double score = 0;         ///< sum of rewards
  double diff = 0;          ///< mean over steps of mean_i |a_i - a^c_i| (teaching episodes)
  double expert_share = 0;  ///< mean share of the expert in a^c
  bool terminated = false;  ///< ended by the task before truncation
  /// Ended by the protective stop: its steps are kept and trained on, but it does not count as
  /// one of the session's teaching episodes.
  bool stopped = false;
  std::int64_t held_ticks = 0;        ///< ticks that sent the hold action (any reason)
  std::int64_t no_command_ticks = 0;  ///< of which: no state, a late input or a bad command
  /// Held ticks by reason (indexed by HoldReason; kNone stays 0).
  std::array<std::int64_t, kHoldReasons> held_by_reason{};
  double duration_s = 0;
};

/// What the GUI draws: an immutable copy of the loop's state after one tick.
struct Snapshot {
  std::int64_t tick = 0;
  Phase phase = Phase::kIdle;
  /// Latched: the robot holds until a deliberate release. Set from the tick that first held the
  /// robot for it, together with `hold` = kStop while the robot runs.
  bool protective_stop = false;
  HoldReason hold = HoldReason::kNone;  ///< why this tick held (kNone: it sent a command)
  std::string pause_reason;             ///< why the episode is paused (empty unless kPaused)
  std::string refused;                  ///< the last command refused, and why (e.g. while stopped)
  std::int64_t episode_held_ticks = 0;  ///< hold ticks of the current (or last) episode
  std::int64_t episode_no_command_ticks = 0;
  /// The current (or last) episode's hold ticks by reason (indexed by HoldReason).
  std::array<std::int64_t, kHoldReasons> episode_held_by_reason{};
  std::int64_t session_held_ticks = 0;  ///< hold ticks since the loop started
  std::int64_t session_no_command_ticks = 0;
  std::int64_t teaching_episodes = 0;  ///< finished teaching episodes that count (not stopped)
  std::int64_t stopped_episodes = 0;   ///< episodes ended by the protective stop
  bool has_record = false;             ///< `record` holds the latest engine step
  StepRecord record;
  Vec command;  ///< what was sent to the environment this tick (the hold action when held)
  double reward = 0;
  double episode_score = 0;         ///< running sum of rewards of the current episode
  double episode_diff = 0;          ///< running mean of mean_i |a_i - a^c_i| in this episode
  double episode_expert_share = 0;  ///< running mean share of the expert in a^c
  std::int64_t episode = 0;         ///< index of the current (or next) episode
  std::int64_t episode_step = 0;
  std::int64_t episode_steps = 0;  ///< steps per episode

  std::string task, method, teacher;
  devices::DeviceStatus teacher_status;
  bool has_input = false;
  devices::InputState input;
  devices::DeviceStatus environment_status{devices::Health::kOk, ""};
  devices::DeviceStatus state_status{devices::Health::kOk, ""};
  devices::DeviceStatus camera_status{devices::Health::kDisconnected, "no camera"};
  /// The session file's recorder (kFailed with the reason once the recording stopped).
  devices::DeviceStatus recording_status{devices::Health::kDisconnected, "not recording"};
  double camera_fps = 0;
  bool has_camera = false;

  std::vector<double> scene;  ///< what SessionParts::scene_probe copied (empty without one)

  TrainingProgress training;
  std::int64_t dataset_rows = 0;
  LoopTimingStats timing;
  /// Finished episodes of the session (replaced only when an episode ends).
  std::shared_ptr<const std::vector<EpisodeSummary>> episodes;
};

struct LoopConfig {
  double rate_hz = 30;   ///< tick rate; 0 runs as fast as possible (tests, batch demos)
  bool realtime = true;  ///< try SCHED_FIFO for the loop thread (kept off when not permitted)
  int realtime_priority = 40;
  int episode_steps = 0;   ///< steps per episode; 0 takes the environment's
  std::uint64_t seed = 0;  ///< episode e starts from the environment's reset(seed + e)
  /// Auto mode (offscreen runs, tests): run `auto_episodes` teaching episodes back to back,
  /// evaluating the agent alone after every `auto_evaluate_every` of them (0 = never), then stop.
  int auto_episodes = 0;
  int auto_evaluate_every = 0;
  /// When the loop reaches Phase::kFinished in auto mode, wait for the last epoch to finish
  /// training before reporting it.
  bool wait_for_last_epoch = true;
  /// Lockstep (reproducible offscreen sessions): the loop runs unpaced whatever rate_hz says, the
  /// training at an episode's end runs to its end before the next tick (the engine trains
  /// synchronously), and the state builder waits for its step's own camera frame; the loop's
  /// steps are the only clock.
  bool lockstep = false;
  /// The seed of an episode's reset (optional): of teaching episode `n` or evaluation `n`, each
  /// counted from 0 in this loop. Without it, episode e resets with seed + e.
  std::function<std::uint64_t(std::int64_t n, bool evaluation)> episode_seed;
};

/// Everything one teaching session needs.
struct SessionParts {
  std::unique_ptr<Environment> environment;
  std::unique_ptr<Teacher> teacher;
  std::unique_ptr<StateBuilder> state;      ///< null: the observation is the state
  std::shared_ptr<devices::Camera> camera;  ///< optional: the GUI's camera feed, its status
  /// Optional, called on the loop thread after each reset and step: copies the physics state the
  /// GUI's scene view draws (e.g. MuJoCo qpos) into Snapshot::scene. Must be cheap.
  std::function<void(std::vector<double>&)> scene_probe;
  /// Optional, called on the loop thread at each publish: the robot's own health (a robot over
  /// the link: what was sent last and how long ago), shown as Snapshot::environment_status while
  /// the environment has not failed. Must be cheap and never block.
  std::function<devices::DeviceStatus()> environment_status;
  /// Optional, called on the loop thread at every step of an episode: the age in seconds of the
  /// robot's newest measured state (a robot over the link that reports its state), or a negative
  /// value while it reports none. A state older than `robot_state_max_age_s` holds the tick with
  /// HoldReason::kRobotStateLate. Must be cheap and never block.
  std::function<double()> robot_state_age_s;
  double robot_state_max_age_s = 0.1;  ///< the link's hold time (the robot holds after 100 ms)
  std::string task_name;
};

enum class Command : std::uint8_t {
  kStartEpisode = 0,  ///< a new teaching episode (ends a running one first)
  kPause = 1,
  kResume = 2,
  kEndEpisode = 3,  ///< end the running episode now (it is trained on)
  kEvaluate = 4,    ///< one episode of the agent alone
};

/// Per-step hand-off to a recorder. Called on the loop thread: it must only copy and enqueue.
using StepSink = std::function<void(const StepRecord& record, const Vec& command, double reward)>;
using EpisodeSink = std::function<void(const EpisodeSummary& summary)>;
/// Called on the loop thread when an episode begins (between episodes: it may allocate).
using EpisodeStartSink = std::function<void(std::int64_t episode, bool evaluation)>;
/// The recorder's health, after waiting up to `flush_timeout_s` (0: do not wait) for the steps
/// handed over so far to reach the disk. Must not block when the timeout is 0.
using RecordingStatusSource = std::function<devices::DeviceStatus(double flush_timeout_s)>;

class TeachingLoop {
 public:
  /// Throws std::invalid_argument when the parts do not fit together (sizes of the environment,
  /// the state builder and the engine), naming the mismatch.
  TeachingLoop(SessionParts parts, EngineConfig engine, LoopConfig loop);
  ~TeachingLoop();
  TeachingLoop(const TeachingLoop&) = delete;
  TeachingLoop& operator=(const TeachingLoop&) = delete;

  /// Start the loop thread (and the teacher's device). Idempotent.
  void start();
  /// Stop the loop thread; waits for the tick in progress and for training to finish.
  void stop();
  bool running() const { return running_.load(); }

  /// Queue an episode command; returns false if the queue is full (it holds 64).
  bool post(Command command);
  /// Latch the protective stop. From the next tick on the robot holds where it is
  /// (Environment::hold_action, the physics keeps running), the agent and the teacher have no
  /// authority, a running episode ends as stopped (EpisodeSummary::stopped), and starting,
  /// resuming or evaluating is refused until release_stop(). A second call changes nothing.
  void protective_stop() { stop_latched_.store(true); }
  /// Release the stop (the GUI asks for a confirmation first). The robot keeps holding, idle:
  /// nothing starts by itself, in auto mode neither (the operator starts the next episode).
  void release_stop() { stop_latched_.store(false); }
  bool stopped() const { return stop_latched_.load(); }

  /// The newest snapshot (null before the first tick). Never blocks.
  std::shared_ptr<const Snapshot> snapshot() const { return snapshots_.latest(); }
  std::uint64_t snapshot_version() const { return snapshots_.version(); }

  /// Run `job` on the loop thread between two ticks while no episode runs (for loading a policy
  /// or a dataset into the engine). `done` (optional) is called on the loop thread afterwards
  /// with an empty string or the error message. Never blocks the loop: the hand-off uses try_lock.
  void run_between_episodes(std::function<void(Engine&)> job,
                            std::function<void(const std::string& error)> done = {});
  /// As run_between_episodes(), and moreover only while no epoch trains or waits to
  /// (Engine::training_idle()): for jobs that change the dataset's rows or install a policy
  /// (Engine::replace_dataset(), Engine::install_policy()). The job stays queued until then;
  /// neither the loop nor the caller waits. Prepare what it installs beside the loop: it runs
  /// between two ticks and should take well under a control period.
  void run_when_training_idle(std::function<void(Engine&)> job,
                              std::function<void(const std::string& error)> done = {});
  /// As above, but served at the next tick whatever the phase (for short, read-only jobs).
  void run_next_tick(std::function<void(Engine&)> job,
                     std::function<void(const std::string& error)> done = {});

  /// The engine's acting policy with its metadata, copied on the loop thread between ticks.
  /// Blocks the caller (not the loop) until the next tick serves it; gives up after `timeout_s`.
  PolicyFile policy_file(double timeout_s = 5.0);

  /// Set the recorder hand-offs; only before start() (throws std::logic_error afterwards).
  void set_step_sink(StepSink sink);
  void set_episode_sink(EpisodeSink sink);
  /// A second hand-off of each finished episode, called on the loop thread after the episode
  /// sink, for whoever shows the results (the GUI posts them to its own thread and returns); only
  /// before start().
  void set_result_sink(EpisodeSink sink);
  void set_episode_start_sink(EpisodeStartSink sink);
  /// Where Snapshot::recording_status comes from; only before start().
  void set_recording_status_source(RecordingStatusSource source);
  /// The recording's health now (any thread), after waiting up to `flush_timeout_s` for the
  /// pending steps; "not recording" without a recorder.
  devices::DeviceStatus recording_status(double flush_timeout_s = 0) const;

  const EngineConfig& engine_config() const { return engine_config_; }
  const LoopConfig& loop_config() const { return loop_config_; }
  /// Read-only access for the thread-safe parts (dataset rows, training progress).
  const Engine& engine() const { return *engine_; }
  const std::shared_ptr<devices::Camera>& camera() const { return parts_.camera; }
  int action_dim() const { return engine_->action_dim(); }
  int heads() const { return engine_->heads(); }
  int episode_steps() const { return episode_steps_; }

  /// Block until the loop reaches Phase::kFinished or kFault, or `timeout_s` passes. Returns
  /// true when finished.
  bool wait_finished(double timeout_s);

 private:
  void thread_main();
  void tick(std::int64_t now_ns);
  void handle(Command c);
  void begin(bool evaluation);
  void finish_episode(bool terminated);
  void run_jobs();
  void publish(const Vec& command, double reward);
  bool step_episode(double& reward);  ///< one step of a teaching or agent-alone episode
  const StepRecord* teacher_step();   ///< null when the teacher is lost (paused)
  const StepRecord* agent_alone_step();
  void pause_teacher_lost(std::string reason);
  void hold_command(HoldReason why);
  void step_environment(bool counts_as_episode_step, double& reward);
  void fault(const std::string& message);

  SessionParts parts_;
  EngineConfig engine_config_;
  LoopConfig loop_config_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<StateBuilder> state_builder_;
  int episode_steps_ = 0;

  // Loop-thread state.
  Phase phase_ = Phase::kIdle;
  Phase paused_from_ = Phase::kTeaching;
  VecF observation_, state_;
  Vec expert_, command_, zero_, hold_;
  HoldReason hold_reason_ = HoldReason::kNone;
  std::string pause_reason_, refused_;
  bool paused_by_teacher_ = false;  ///< the pause is a teacher lost or failed (held as such)
  bool stop_seen_ = false, episode_stopped_ = false, env_live_ = false;
  std::array<std::int64_t, kHoldReasons> episode_by_reason_{};
  std::int64_t episode_held_ = 0, episode_no_command_ = 0, session_held_ = 0,
               session_no_command_ = 0, teaching_episodes_ = 0, stopped_episodes_ = 0;
  const StepRecord* last_record_ = nullptr;  // the engine's record of the last step
  std::int64_t episode_step_ = 0, ticks_ = 0, auto_done_ = 0;
  std::int64_t camera_frame_ = -1;
  double score_ = 0;
  std::int64_t episode_start_ns_ = 0;
  std::int64_t episodes_started_ = 0;
  std::int64_t teachings_started_ = 0, evaluations_started_ = 0;  // for LoopConfig::episode_seed
  bool evaluation_ = false, pending_eval_ = false, pending_finish_ = false;
  devices::DeviceStatus env_status_{devices::Health::kOk, ""};
  RecordingStatusSource recording_source_;
  devices::DeviceStatus recording_status_{devices::Health::kDisconnected, "not recording"};
  std::shared_ptr<const std::vector<EpisodeSummary>> episodes_ =
      std::make_shared<const std::vector<EpisodeSummary>>();
  LoopTimer timer_;
  LoopTimingStats timing_;
  std::int64_t last_stats_ns_ = 0;
  bool training_now_ = false;  // an epoch was training at the last publish
  TrainingProgress progress_;
  std::int64_t dataset_rows_ = 0, last_progress_tick_ = 0, progress_every_ = 8;

  CommandQueue<Command, 64> commands_;
  std::atomic<bool> stop_latched_{false};
  std::atomic<bool> running_{false};
  std::atomic<bool> quit_{false};
  std::atomic<int> phase_public_{0};
  LatestValue<Snapshot> snapshots_;
  std::thread thread_;
  // Waits beside the loop for the engine's training to go idle (Engine::wait_for_training blocks,
  // so the loop asks this thread and polls the answer).
  void waiter_main();
  std::thread waiter_;
  std::atomic<std::int64_t> wait_requested_{0}, wait_served_{0};
  std::int64_t wait_token_ = 0;

  struct Job {
    std::function<void(Engine&)> run;
    std::function<void(const std::string&)> done;
    bool idle_only = true;
    bool training_idle = false;  ///< also waits for Engine::training_idle()
  };
  void add_job(Job job);
  std::mutex jobs_mutex_;
  std::vector<Job> jobs_;  // guarded by jobs_mutex_
  std::atomic<int> job_count_{0};

  StepSink step_sink_;  // fixed before start()
  EpisodeSink episode_sink_;
  EpisodeSink result_sink_;
  EpisodeStartSink episode_start_sink_;
};

}  // namespace cubedagger::session
