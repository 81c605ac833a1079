#include "cubedagger/record/session_replay.hpp"

#include <algorithm>
#include <chrono>

namespace cubedagger::record {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

SessionReplay::SessionReplay(const std::string& path)
    : store_(std::make_unique<SessionStore>(path, OpenMode::kReadOnly, OpenCheck::kDeferred)) {
  keys_ = store_->step_keys();
  if (keys_.empty())
    throw SessionError(SessionErrorKind::kMismatch,
                       "session file '" + path +
                           "' holds no steps: there is nothing to replay. Record a session into "
                           "it first (File > New session, Record) or open another file.");
  episodes_ = store_->episodes();
  // Every step's episode has a row (the store writes one with the first step): else the file is
  // damaged.
  std::vector<std::int64_t> known;
  for (const EpisodeInfo& e : episodes_) known.push_back(e.episode);
  for (const StepKey& k : keys_)
    if (!std::binary_search(known.begin(), known.end(), k.episode))
      throw SessionError(SessionErrorKind::kCorrupt,
                         "session file '" + path + "': steps of episode " +
                             std::to_string(k.episode) +
                             " belong to no episode row. The file is damaged; 'cubedagger inspect "
                             "FILE --check' lists what else is.");
  starts_.resize(episodes_.size());
  std::size_t k = 0;
  for (std::size_t e = 0; e < episodes_.size(); ++e) {
    while (k < keys_.size() && keys_[k].episode < episodes_[e].episode) ++k;
    starts_[e] = std::int64_t(k);
  }
  frame_count_ = store_->frame_count();
  const std::string options = store_->meta(kFrameOptionsKey);
  if (!options.empty()) {
    frame_options_ = frame_options_from_json(options, path);
    frame_options_stored_ = true;
  }
}

std::size_t SessionReplay::episode_at(std::int64_t position) const {
  position = std::clamp<std::int64_t>(position, 0, size() - 1);
  const StepKey k = keys_[std::size_t(position)];
  const auto it =
      std::lower_bound(episodes_.begin(), episodes_.end(), k.episode,
                       [](const EpisodeInfo& e, std::int64_t v) { return e.episode < v; });
  return std::size_t(it - episodes_.begin());
}

SessionReplay::Step SessionReplay::seek(std::int64_t position) const {
  Step s;
  s.position = std::clamp<std::int64_t>(position, 0, size() - 1);
  s.key = keys_[std::size_t(s.position)];
  s.episode = episode_at(s.position);
  const auto t0 = std::chrono::steady_clock::now();
  auto row = store_->step(episodes_[s.episode], s.key.step);
  if (!row)
    throw SessionError(SessionErrorKind::kIo,
                       "session file '" + path() + "': step " + std::to_string(s.key.step) +
                           " of episode " + std::to_string(s.key.episode) +
                           " vanished while it was open. Another program changed the file; open "
                           "it again.");
  s.row = std::move(*row);
  auto frame = store_->frame_at_or_before(s.key);
  s.read_ms = ms_since(t0);
  if (frame) {
    const auto t1 = std::chrono::steady_clock::now();
    s.image = decode_frame(frame->jpeg, "session file '" + path() + "': the frame of step " +
                                            std::to_string(frame->step) + " of episode " +
                                            std::to_string(frame->episode));
    s.decode_ms = ms_since(t1);
    s.has_frame = true;
    s.frame = std::move(*frame);
    s.frame.jpeg.clear();
  }
  return s;
}

std::string SessionReplay::FileCheck::run() {
  try {
    SessionStore store(path_, OpenMode::kReadOnly, OpenCheck::kDeferred);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (cancelled_) return {};
      store_ = &store;
    }
    std::string result = store.verify();
    std::lock_guard<std::mutex> lock(mutex_);
    store_ = nullptr;
    return cancelled_ ? std::string() : result;
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    store_ = nullptr;
    return cancelled_ ? std::string() : std::string(e.what());
  }
}

void SessionReplay::FileCheck::cancel() {
  std::lock_guard<std::mutex> lock(mutex_);
  cancelled_ = true;
  if (store_) store_->interrupt();
}

std::string SessionReplay::no_frames_reason() const {
  if (frame_count_ > 0) return {};
  if (schema_version() < 3)
    return "no camera frames: the file is in session format " + std::to_string(schema_version()) +
           ", recorded before sessions kept frames";
  if (frame_options_stored_ && frame_options_.every_steps > 0)
    return "no camera frames: the session kept none (no camera frame arrived while it recorded)";
  return "no camera frames: the session was recorded with frames off (record with "
         "--record-frames N, or Frames every N steps in the session dialog)";
}

}  // namespace cubedagger::record
