#pragma once
// Recording of a studio session into a session file (record/): every step, the episode
// boundaries and outcomes, the engine configuration of each episode and a policy snapshot (with
// the optimiser state) whenever training published a new policy, so that the file can be resumed
// in the studio or by `cubedagger run --resume`. Recording can be switched on and off while the
// session runs; a switch takes effect at the next episode boundary.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/recorder.hpp"
#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::studio {

class FrameTap;

/// What a recorded session file says about itself, for resuming it.
struct RecordedSession {
  std::string task, method;
  std::uint64_t seed = 0;
  std::int64_t episodes = 0;      ///< stored episodes
  std::int64_t next_episode = 0;  ///< the index the next episode gets
  EngineConfig config;            ///< of the last episode that stored one
  /// The scooping robot's action space ("target" or "rate") as that episode stored it; empty
  /// when it stored none (files recorded before it was stored: they were taught with targets).
  std::string action;
  /// The learning settings that episode did not store (older files), which resume with the
  /// paper's values: "action space", "beta of the beta-NLL", "passes per episode".
  std::vector<std::string> not_stored;
};
/// Read a session file's task, method and configuration. Throws std::runtime_error naming the
/// file and the problem (not a session file, no configuration stored, ...).
RecordedSession read_recorded_session(const std::string& path);
/// Throws std::invalid_argument when `path` already holds episodes (a new recording there would
/// mix two sessions): resume it or choose another file.
void refuse_used_file(const std::string& path);

/// The meta key under which a recorded episode's hold counts are stored (as JSON: "held" and one
/// count per reason, e.g. {"held": 40, "teacher lost": 31, "camera frame late": 9}).
inline std::string episode_holds_key(std::int64_t episode) {
  return "episode_holds/" + std::to_string(episode);
}

class SessionRecording {
 public:
  /// `config` is the session engine's configuration (with its sizes); `action` the scooping
  /// robot's action space, stored with each episode's parameters (empty: none, other tasks);
  /// `frames` how often a camera frame is kept (a session with a camera only; frame_tap.hpp).
  SessionRecording(std::string task, EngineConfig config, std::string action = {},
                   record::FrameOptions frames = {});
  ~SessionRecording();

  /// Install the loop's hand-offs (before the loop starts).
  void install(session::TeachingLoop& loop);

  /// GUI thread: record into `path` from the next episode on; an empty path stops recording at
  /// the end of the running episode. Throws std::exception naming the problem when the file
  /// cannot be opened or already holds another session's episodes (unless `resume`).
  void switch_to(const std::string& path, bool resume = false);
  /// The file recorded into (or about to be), empty when not recording.
  std::string path() const;
  bool active() const { return !path().empty(); }
  /// Status line of the recorder (empty when not recording).
  record::RecorderStatus status() const;
  /// The recorder's health for the device panel: lost steps (stopped, dropped, rejected) are a
  /// failure, a full disk still being retried is not yet one. With `flush_timeout_s` > 0 it
  /// first waits that long for the writer to commit what it holds.
  devices::DeviceStatus device_status(double flush_timeout_s) const;

  /// After the loop stopped: store the final policy, end an open episode, close the file.
  /// Returns a message when something could not be written (empty otherwise).
  std::string finish(const session::TeachingLoop& loop);

 private:
  struct Target {
    std::shared_ptr<record::Recorder> recorder;
    std::string path;
  };
  // Loop thread, between episodes.
  void on_episode_start(const session::TeachingLoop& loop, std::int64_t episode, bool evaluation);
  void on_episode_end(const session::EpisodeSummary& s);
  void save_policy_if_new(const Engine& engine);

  std::string task_;
  EngineConfig config_;
  std::string action_;
  record::FrameOptions frames_;
  std::unique_ptr<FrameTap> frame_tap_;  // with a camera and frames_.every_steps > 0

  mutable std::mutex mutex_;
  Target requested_;  // guarded by mutex_: what the GUI asked for
  bool changed_ = false;

  // Loop-thread state (the step sink reads `active_` on the loop thread only).
  std::shared_ptr<record::Recorder> active_;
  std::int64_t first_ = 0;          // the file's index of the first episode recorded this run
  std::int64_t base_episode_ = 0;   // the loop's episode index recorded as first_
  std::int64_t open_episode_ = -1;  // the file's index of the episode in progress (-1: none)
  // The file's index of the newest episode, and of the one that just ended: the last step of an
  // episode reaches the step sink after the episode's end (and, in auto mode, after the next
  // episode's start); a step whose index in its episode is not 0 then belongs to the ended one.
  std::int64_t step_episode_ = -1, ended_episode_ = -1;
  std::int64_t saved_version_ = -1;
  // The step as stored: the engine numbers its teaching episodes only, the file numbers every
  // episode of the session (evaluations too); copied into this preallocated record.
  StepRecord step_;
};

}  // namespace cubedagger::studio
