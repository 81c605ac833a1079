#include "cubedagger/record/recorder.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace cubedagger::record {

std::int64_t unix_time_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

// Largest number of steps in one transaction (about 25 MB at the real-robot size).
constexpr std::uint64_t kMaxBatch = 4096;

}  // namespace

Recorder::Recorder(const std::string& path, const RecorderConfig& config)
    : path_(path), config_(config) {
  if (config.state_dim <= 0 || config.action_dim <= 0 || config.heads < 0 || config.capacity < 2)
    throw SessionError(SessionErrorKind::kMismatch,
                       "recorder for '" + path + "': state_dim (" +
                           std::to_string(config.state_dim) + ") and action_dim (" +
                           std::to_string(config.action_dim) +
                           ") must be positive, heads non-negative and capacity at least 2.");
  store_ = std::make_unique<SessionStore>(path, OpenMode::kReadWrite);
  first_free_episode_ = store_->next_episode();
  slots_.resize(config.capacity);
  for (Slot& s : slots_) s.rec.resize(config.heads, config.action_dim, config.state_dim);
  writer_ = std::thread([this] { writer_main(); });
}

Recorder::~Recorder() { close(); }

bool Recorder::sizes_match(const StepRecord& r) const noexcept {
  const Eigen::Index S = config_.state_dim, A = config_.action_dim, K = config_.heads;
  auto mat_ok = [&](const Mat& m) { return m.rows() == K && m.cols() == A; };
  return r.state.size() == S && r.expert_action.size() == A && mat_ok(r.means) &&
         mat_ok(r.scales) && mat_ok(r.noise) && mat_ok(r.candidates) && r.weights.size() == K + 1 &&
         r.rho.size() == A && r.p.size() == A && r.agent_action.size() == A &&
         r.executed.size() == A;
}

bool Recorder::push(const StepRecord& rec, double reward, bool in_dataset) noexcept {
  if (stopped_.load(std::memory_order_relaxed)) {
    not_recorded_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (!sizes_match(rec)) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::uint64_t h = head_.load(std::memory_order_relaxed);
  const std::uint64_t t = tail_.load(std::memory_order_acquire);
  if (h - t >= slots_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  Slot& s = slots_[h % slots_.size()];
  // Same sizes on both sides (checked above): Eigen copies into the existing buffers.
  s.rec = rec;
  s.reward = reward;
  s.in_dataset = in_dataset && rec.has_expert;
  s.wall_time_ns = unix_time_ns();
  head_.store(h + 1, std::memory_order_release);
  return true;
}

void Recorder::add_event(std::shared_ptr<Event> ev) {
  {
    std::lock_guard<std::mutex> lk(events_mutex_);
    // Events come from the control thread and the frame encoder: keep their order of sequence
    // numbers (a frame read head_ before a step arrived may be queued after that step's event).
    ev->seq = std::max(ev->seq, last_seq_);
    last_seq_ = ev->seq;
    events_.push_back(std::move(ev));
    ++events_added_;
  }
  {
    std::lock_guard<std::mutex> lk(wake_mutex_);
    wake_ = true;
  }
  wake_cv_.notify_one();
}

void Recorder::begin_episode(const EpisodeInfo& info) {
  auto ev = std::make_shared<Event>();
  ev->kind = Event::Kind::kBegin;
  ev->seq = head_.load(std::memory_order_acquire);
  ev->info = info;
  if (ev->info.start_unix_s == 0) ev->info.start_unix_s = double(unix_time_ns()) * 1e-9;
  if (ev->info.state_dim == 0) ev->info.state_dim = config_.state_dim;
  if (ev->info.action_dim == 0) ev->info.action_dim = config_.action_dim;
  if (ev->info.heads == 0) ev->info.heads = config_.heads;
  ev->info.ended = false;
  add_event(std::move(ev));
}

void Recorder::end_episode(std::int64_t episode, const std::string& outcome, double score) {
  auto ev = std::make_shared<Event>();
  ev->kind = Event::Kind::kEnd;
  ev->seq = head_.load(std::memory_order_acquire);
  ev->info.episode = episode;
  ev->info.outcome = outcome;
  ev->info.score = score;
  ev->info.end_unix_s = double(unix_time_ns()) * 1e-9;
  add_event(std::move(ev));
}

void Recorder::save_policy(const PolicyFile& file, std::int64_t episodes,
                           std::int64_t policy_version) {
  auto ev = std::make_shared<Event>();
  ev->kind = Event::Kind::kPolicy;
  ev->seq = head_.load(std::memory_order_acquire);
  ev->policy_bytes = encode_policy(file);
  ev->policy_episodes = episodes;
  ev->policy_version = policy_version;
  ev->info.end_unix_s = double(unix_time_ns()) * 1e-9;
  add_event(std::move(ev));
}

void Recorder::set_meta(const std::string& key, const std::string& value) {
  auto ev = std::make_shared<Event>();
  ev->kind = Event::Kind::kMeta;
  ev->seq = head_.load(std::memory_order_acquire);
  ev->meta_key = key;
  ev->meta_value = value;
  add_event(std::move(ev));
}

bool Recorder::put_frame(FrameRow frame) {
  if (stopped_.load() || stop_.load()) {
    frames_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  {
    std::lock_guard<std::mutex> lk(events_mutex_);
    if (frames_pending_ >= config_.max_pending_frames) {
      frames_dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    ++frames_pending_;
  }
  auto ev = std::make_shared<Event>();
  ev->kind = Event::Kind::kFrame;
  ev->seq = head_.load(std::memory_order_acquire);
  ev->frame = std::move(frame);
  add_event(std::move(ev));
  return true;
}

bool Recorder::write_pending() {
  const std::uint64_t t = tail_.load(std::memory_order_relaxed);
  std::uint64_t h = head_.load(std::memory_order_acquire);
  h = std::min(h, t + kMaxBatch);
  std::vector<std::shared_ptr<const Event>> evs;
  {
    std::lock_guard<std::mutex> lk(events_mutex_);
    for (const auto& ev : events_) {
      if (ev->seq > h) break;
      evs.push_back(ev);
    }
  }
  if (h == t && evs.empty()) return true;

  const std::int64_t start = steady_ns();
  try {
    if (config_.before_commit) config_.before_commit();
    store_->begin_transaction();
    std::size_t ei = 0;
    auto apply = [&](const Event& ev) {
      switch (ev.kind) {
        case Event::Kind::kBegin:
          store_->put_episode(ev.info);
          break;
        case Event::Kind::kEnd:
          store_->end_episode(ev.info.episode, ev.info.end_unix_s, ev.info.outcome, ev.info.score);
          break;
        case Event::Kind::kPolicy:
          store_->put_policy(ev.policy_episodes, ev.policy_version, ev.info.end_unix_s,
                             ev.policy_bytes);
          break;
        case Event::Kind::kMeta:
          store_->set_meta(ev.meta_key, ev.meta_value);
          break;
        case Event::Kind::kFrame:
          store_->put_frame(ev.frame);
          break;
      }
    };
    for (std::uint64_t seq = t; seq < h; ++seq) {
      while (ei < evs.size() && evs[ei]->seq <= seq) apply(*evs[ei++]);
      const Slot& s = slots_[seq % slots_.size()];
      store_->put_step(s.rec, s.reward, s.in_dataset, s.wall_time_ns);
    }
    while (ei < evs.size()) apply(*evs[ei++]);
    store_->commit();
  } catch (const std::exception& e) {
    // SessionError from the store (disk full, read-only, I/O), or memory exhaustion: keep the
    // steps in the ring; the writer retries or stops (writer_main).
    store_->rollback();
    const auto* se = dynamic_cast<const SessionError*>(&e);
    last_error_kind_ = se ? se->kind() : SessionErrorKind::kDiskFull;  // bad_alloc: may pass
    last_error_ = e.what();
    std::lock_guard<std::mutex> lk(status_mutex_);
    status_.ok = false;
    status_.message =
        last_error_ + " Recording continues in memory (" + std::to_string(head_.load() - t) +
        " steps waiting, room for " + std::to_string(slots_.size()) + "); retrying every " +
        seconds(config_.retry_period_s) + " for at most " + seconds(config_.give_up_after_s) + ".";
    ++status_.failures;
    return false;
  }
  const double ms = double(steady_ns() - start) * 1e-6;
  tail_.store(h, std::memory_order_release);
  {
    std::lock_guard<std::mutex> lk(events_mutex_);
    std::uint64_t frames = 0;
    for (std::size_t i = 0; i < evs.size(); ++i) {
      if (events_.front()->kind == Event::Kind::kFrame) ++frames;
      events_.pop_front();
    }
    events_applied_ += evs.size();
    frames_pending_ -= std::size_t(frames);
    frames_written_.fetch_add(frames, std::memory_order_relaxed);
  }
  {
    std::lock_guard<std::mutex> lk(status_mutex_);
    const bool was_failing = !status_.ok && status_.failures > 0;
    status_.ok = true;
    if (was_failing) status_.message.clear();
    ++status_.commits;
    status_.last_commit_unix_s = double(unix_time_ns()) * 1e-9;
    status_.max_commit_ms = std::max(status_.max_commit_ms, ms);
  }
  { std::lock_guard<std::mutex> lk(wake_mutex_); }
  done_cv_.notify_all();
  return true;
}

void Recorder::writer_main() {
  // Below the control loop and the training thread in the scheduler's eyes (Linux nice applies
  // per thread): it needs well under 1 % of a core at 30 Hz, but must not take the loop's turn.
  // Failure (no permission) is harmless.
  (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 5);
  const auto period = std::chrono::duration<double>(config_.batch_period_s);
  const auto retry = std::chrono::duration<double>(config_.retry_period_s);
  bool failing = false;
  std::int64_t failing_since_ns = 0;
  auto all_committed = [&] {
    if (head_.load(std::memory_order_acquire) != tail_.load(std::memory_order_relaxed))
      return false;
    std::lock_guard<std::mutex> lk(events_mutex_);
    return events_.empty();
  };
  while (true) {
    {
      std::unique_lock<std::mutex> lk(wake_mutex_);
      // While the disk fails only the retry period (or giving up at close) ends the wait.
      wake_cv_.wait_for(lk, failing ? retry : period, [&] {
        if (give_up_.load()) return true;
        if (failing) return false;
        return wake_ || stop_.load();
      });
      wake_ = false;
    }
    const bool was_failing = failing;
    failing = !write_pending();
    if (failing && !was_failing) failing_since_ns = steady_ns();
    // Only a full disk (or exhausted memory) may mend while we wait; anything else, or a full
    // disk that stays full past give_up_after_s, stops the recording.
    if (failing && (last_error_kind_ != SessionErrorKind::kDiskFull ||
                    double(steady_ns() - failing_since_ns) * 1e-9 >= config_.give_up_after_s)) {
      stop_recording();
      break;
    }
    if (give_up_.load()) break;
    if (stop_.load() && !failing && all_committed()) break;
  }
  { std::lock_guard<std::mutex> lk(wake_mutex_); }
  done_cv_.notify_all();
}

bool Recorder::flush(double timeout_s) {
  const std::uint64_t target_head = head_.load(std::memory_order_acquire);
  std::uint64_t target_events;
  {
    std::lock_guard<std::mutex> lk(events_mutex_);
    target_events = events_added_;
  }
  auto done = [&] {
    if (stopped_.load()) return true;  // nothing more will be committed
    if (tail_.load(std::memory_order_acquire) < target_head) return false;
    std::lock_guard<std::mutex> lk(events_mutex_);
    return events_applied_ >= target_events;
  };
  std::unique_lock<std::mutex> lk(wake_mutex_);
  if (!writer_.joinable()) return done();
  wake_ = true;
  wake_cv_.notify_one();
  return done_cv_.wait_for(lk, std::chrono::duration<double>(timeout_s), done) && !stopped_.load();
}

void Recorder::stop_recording() {
  const std::uint64_t written = tail_.load(std::memory_order_relaxed);
  const std::uint64_t waiting = head_.load(std::memory_order_acquire) - written;
  std::string fix;
  switch (last_error_kind_) {
    case SessionErrorKind::kDiskFull:
      fix = "the disk stayed full for " + seconds(config_.give_up_after_s);
      break;
    case SessionErrorKind::kReadOnly:
      fix = "the disk is read-only";
      break;
    default:
      fix = "the disk reported an error";
      break;
  }
  {
    std::lock_guard<std::mutex> lk(status_mutex_);
    status_.ok = false;
    status_.stopped = true;
    status_.stop_kind = last_error_kind_;
    status_.lost_at_stop = waiting;
    status_.message = "RECORDING STOPPED (" + fix + "): " + last_error_ + " The file keeps the " +
                      std::to_string(written) + " steps committed before the failure; " +
                      std::to_string(waiting) +
                      " steps that were waiting in memory were not written, and later steps are "
                      "not recorded.";
  }
  stopped_.store(true);
  // Close the connection now: a failing disk gets no more writes from this recording.
  store_.reset();
}

RecorderStatus Recorder::status() const {
  RecorderStatus s;
  {
    std::lock_guard<std::mutex> lk(status_mutex_);
    s = status_;
  }
  s.pushed = head_.load(std::memory_order_acquire);
  s.written = tail_.load(std::memory_order_acquire);
  s.dropped = dropped_.load(std::memory_order_relaxed);
  s.rejected = rejected_.load(std::memory_order_relaxed);
  s.not_recorded = not_recorded_.load(std::memory_order_relaxed);
  s.frames_written = frames_written_.load(std::memory_order_relaxed);
  s.frames_dropped = frames_dropped_.load(std::memory_order_relaxed);
  if (s.not_recorded > 0)
    s.message.append(" ")
        .append(std::to_string(s.not_recorded))
        .append(" steps after the stop were not recorded.");
  if (s.dropped > 0 || s.rejected > 0) {
    s.ok = false;
    std::string loss;
    if (s.dropped > 0)
      loss += std::to_string(s.dropped) + " steps were DROPPED because the session file '" + path_ +
              "' could not keep up (the recording queue was full)";
    if (s.rejected > 0)
      loss += std::string(loss.empty() ? "" : "; ") + std::to_string(s.rejected) +
              " steps were rejected because their sizes differ from the recorder's (state " +
              std::to_string(config_.state_dim) + ", actions " +
              std::to_string(config_.action_dim) + ", heads " + std::to_string(config_.heads) + ")";
    s.message = s.message.empty() ? loss + "." : s.message + " " + loss + ".";
  }
  return s;
}

bool Recorder::close(double timeout_s) {
  if (closed_) return status().ok;
  closed_ = true;
  auto all_committed = [&] {
    if (head_.load(std::memory_order_acquire) != tail_.load(std::memory_order_acquire))
      return false;
    std::lock_guard<std::mutex> lk(events_mutex_);
    return events_.empty();
  };
  {
    std::lock_guard<std::mutex> lk(wake_mutex_);
    stop_.store(true);
  }
  wake_cv_.notify_one();
  {
    std::unique_lock<std::mutex> lk(wake_mutex_);
    done_cv_.wait_for(lk, std::chrono::duration<double>(timeout_s),
                      [&] { return stopped_.load() || all_committed(); });
    give_up_.store(true);
  }
  wake_cv_.notify_one();
  if (writer_.joinable()) writer_.join();
  const bool all_written = all_committed();
  const RecorderStatus s = status();
  if (all_written && store_) store_->close_clean();
  store_.reset();
  return all_written && s.ok;
}

}  // namespace cubedagger::record
