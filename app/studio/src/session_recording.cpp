#include "session_recording.hpp"

#include <filesystem>
#include <stdexcept>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/record/session_tools.hpp"
#include "frame_tap.hpp"
#include "session_results.hpp"

namespace cubedagger::studio {
namespace {

double unix_now_s() { return double(record::unix_time_ns()) * 1e-9; }

}  // namespace

RecordedSession read_recorded_session(const std::string& path) {
  record::SessionStore store(path, record::OpenMode::kReadOnly);
  RecordedSession r;
  const auto episodes = store.episodes();
  r.episodes = std::int64_t(episodes.size());
  r.next_episode = store.next_episode();
  if (episodes.empty())
    throw std::runtime_error("'" + path +
                             "' holds no episode yet: there is nothing to resume (start a new "
                             "session recording into it instead)");
  r.config = record::session_engine_config(store);
  r.seed = r.config.seed;
  r.method = r.config.method.name;
  for (const auto& e : episodes) {
    if (e.mode == "teach") {
      r.task = e.task;
      r.method = e.method;
      if (e.params_json.empty() || e.params_json == "{}") continue;
      // session_engine_config() above has read these same parameters.
      const record::Json j = record::json_parse(e.params_json, "parameters");
      r.action.clear();
      r.not_stored.clear();
      if (j.contains("environment") && j["environment"].is_object() &&
          j["environment"].contains("action"))
        r.action = record::json_string(j["environment"]["action"], "environment.action");
      else
        r.not_stored.push_back("action space");
      if (!j.contains("nll_beta")) r.not_stored.push_back("beta of the beta-NLL");
      if (!j.contains("epochs_per_episode")) r.not_stored.push_back("passes per episode");
      if (!j.contains("normalization")) r.not_stored.push_back("input normalisation");
      if (!j.contains("optimizer") || !j["optimizer"].is_object() ||
          !j["optimizer"].contains("bias_correction"))
        r.not_stored.push_back("bias correction");
    }
  }
  if (!r.action.empty() && r.action != "target" && r.action != "rate")
    throw std::runtime_error("'" + path + "' stores the unknown action space '" + r.action +
                             "' (known: target, rate): it was written by a newer studio");
  if (r.task.empty()) r.task = episodes.back().task;
  return r;
}

void refuse_used_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  record::SessionStore store(path, record::OpenMode::kReadOnly);
  const std::int64_t n = store.next_episode();
  if (n > 0)
    throw std::invalid_argument("the session file '" + path + "' already holds " +
                                std::to_string(n) +
                                " episodes: resume it (Session > Resume session...) or record to "
                                "a new file");
}

SessionRecording::SessionRecording(std::string task, EngineConfig config, std::string action,
                                   record::FrameOptions frames)
    : task_(std::move(task)),
      config_(std::move(config)),
      action_(std::move(action)),
      frames_(frames) {}

SessionRecording::~SessionRecording() = default;

void SessionRecording::install(session::TeachingLoop& loop) {
  const session::TeachingLoop* l = &loop;
  if (frames_.every_steps > 0 && loop.camera())
    frame_tap_ = std::make_unique<FrameTap>(loop.camera(), frames_);
  FrameTap* tap = frame_tap_.get();
  loop.set_episode_start_sink(
      [this, l](std::int64_t e, bool evaluation) { on_episode_start(*l, e, evaluation); });
  loop.set_step_sink([this, l, tap](const StepRecord& rec, const Vec&, double reward) {
    std::int64_t episode = step_episode_;
    if (ended_episode_ >= 0) {
      if (rec.step != 0) episode = ended_episode_;
      ended_episode_ = -1;
    }
    if (!active_ || episode < 0) return;
    step_ = rec;  // same sizes every step: no allocation
    step_.episode = episode;
    // While the protective stop holds, nothing enters the dataset (the engine records nothing).
    if (active_->push(step_, reward, rec.has_expert && !l->stopped()) && tap)
      tap->step_recorded(episode, rec.step);
  });
  loop.set_episode_sink([this](const session::EpisodeSummary& s) { on_episode_end(s); });
}

void SessionRecording::switch_to(const std::string& path, bool resume) {
  std::shared_ptr<record::Recorder> recorder;
  if (!path.empty()) {
    if (!resume) refuse_used_file(path);
    record::RecorderConfig rc;
    rc.state_dim = config_.policy.state_dim;
    rc.action_dim = config_.policy.action_dim;
    rc.heads = config_.policy.heads;
    recorder = std::make_shared<record::Recorder>(path, rc);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  requested_ = {std::move(recorder), path};
  changed_ = true;
}

std::string SessionRecording::path() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return requested_.path;
}

record::RecorderStatus SessionRecording::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return requested_.recorder ? requested_.recorder->status() : record::RecorderStatus{};
}

devices::DeviceStatus SessionRecording::device_status(double flush_timeout_s) const {
  std::shared_ptr<record::Recorder> recorder;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    recorder = requested_.recorder;
  }
  if (!recorder) return {devices::Health::kDisconnected, "not recording"};
  if (flush_timeout_s > 0) recorder->flush(flush_timeout_s);
  const record::RecorderStatus st = recorder->status();
  if (st.ok) {
    std::string frames;
    if (frame_tap_)
      frames = ", " + std::to_string(st.frames_written) + " camera frames (" +
               std::to_string(frame_tap_->skipped() + st.frames_dropped) + " skipped)";
    return {devices::Health::kOk,
            std::to_string(st.written) + " steps" + frames + " in " + recorder->path()};
  }
  const bool lost = st.stopped || st.dropped > 0 || st.rejected > 0 || st.not_recorded > 0;
  return {lost ? devices::Health::kFailed : devices::Health::kConnecting, st.message};
}

void SessionRecording::save_policy_if_new(const Engine& engine) {
  if (!active_) return;
  const std::int64_t version = engine.training_progress().policy_version;
  if (version == saved_version_) return;
  active_->save_policy(engine.policy_file(), engine.episode(), version);
  saved_version_ = version;
}

void SessionRecording::on_episode_start(const session::TeachingLoop& loop, std::int64_t e,
                                        bool evaluation) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (changed_) {
      active_ = requested_.recorder;
      step_episode_ = -1;
      first_ = active_ ? active_->first_free_episode() : 0;
      base_episode_ = e;
      saved_version_ = -1;
      changed_ = false;
      if (frame_tap_) frame_tap_->set_recorder(active_);
      // How often this session keeps a camera frame (none without a camera), for the replay.
      record::FrameOptions kept = frames_;
      if (!frame_tap_) kept.every_steps = 0;
      if (active_) active_->set_meta(record::kFrameOptionsKey, record::frame_options_json(kept));
    }
  }
  if (!active_) return;
  // The policy that acts in this episode, with its optimiser state, when training published a
  // new one since the last snapshot.
  save_policy_if_new(loop.engine());
  record::EpisodeInfo info = record::episode_info(first_ + e - base_episode_, task_, config_,
                                                  evaluation ? "deploy" : "teach");
  if (!action_.empty()) {
    // Beside the engine's configuration: what the robot's action means.
    record::Json j = record::engine_config_json(config_);
    j["environment"] = {{"action", action_}};
    info.params_json = record::json_dump(j);
  }
  info.start_unix_s = unix_now_s();
  active_->begin_episode(info);
  open_episode_ = step_episode_ = info.episode;
}

void SessionRecording::on_episode_end(const session::EpisodeSummary& s) {
  if (active_ && open_episode_ >= 0) {
    const std::int64_t episode = first_ + s.episode - base_episode_;
    active_->end_episode(episode,
                         s.stopped      ? "stopped"
                         : s.terminated ? "failure"
                                        : "truncated",
                         s.score);
    // Why the robot held, tick by tick, in the file's meta table (the steps record only the
    // ticks that sent a command): {"held": N, "teacher lost": n, "camera frame late": m, ...}.
    record::Json holds = {{"held", s.held_ticks}};
    for (int r = 1; r < session::kHoldReasons; ++r)
      if (s.held_by_reason[std::size_t(r)] > 0)
        holds[session::to_string(session::HoldReason(r))] = s.held_by_reason[std::size_t(r)];
    active_->set_meta(episode_holds_key(episode), record::json_dump(holds));
    // The result the panel of the agent-alone evaluations shows (session_results.hpp).
    active_->set_meta(episode_result_key(episode), episode_result_json(s));
  }
  ended_episode_ = open_episode_;
  open_episode_ = -1;  // the recorder switches at the next episode start, if asked to
}

std::string SessionRecording::finish(const session::TeachingLoop& loop) {
  // The loop has stopped: its thread no longer calls the hand-offs.
  std::shared_ptr<record::Recorder> rec = active_;
  if (!rec) return {};
  if (open_episode_ >= 0) {
    const auto snap = loop.snapshot();
    rec->end_episode(open_episode_, "aborted", snap ? snap->episode_score : 0.0);
    open_episode_ = -1;
  }
  save_policy_if_new(loop.engine());  // the policy after the last epoch
  if (frame_tap_) frame_tap_->set_recorder(nullptr);
  const bool complete = rec->close(5.0);
  const record::RecorderStatus st = rec->status();
  active_.reset();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    requested_ = {};
    changed_ = false;
  }
  if (complete && st.ok) return {};
  return "recording to '" + rec->path() + "' is incomplete: " + st.message;
}

}  // namespace cubedagger::studio
