#pragma once
// A recorded session opened for scrubbing (the studio's replay window, bench_record's seeks):
// the timeline of every stored step, of which only the keys are held in memory (16 bytes a
// step), and seek(), which reads one step and the frame kept for it through the primary-key
// indexes (O(log n) each) and decodes that one frame. Nothing else is loaded: a 54k-step
// session with a frame per step opens in about the time it takes to read its keys.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {

class SessionReplay {
 public:
  /// What seek() read for one position of the timeline.
  struct Step {
    std::int64_t position = 0;
    StepKey key;
    std::size_t episode = 0;  ///< index into episodes()
    StepRow row;
    bool has_frame = false;  ///< a frame was kept at or before this step in its episode
    FrameRow frame;          ///< its row (jpeg cleared once decoded)
    cv::Mat image;           ///< the decoded frame (8-bit BGR), empty without one
    double read_ms = 0;      ///< reading the step's and the frame's rows
    double decode_ms = 0;    ///< decoding the JPEG
  };

  /// Opens read-only (the file is never changed) without the whole-file check (OpenCheck::
  /// kDeferred: a damaged page is reported by the seek that reaches it; run check_file() on
  /// another thread for the rest). Throws SessionError naming the file, the problem and the
  /// fix: missing, not a session, corrupt, newer format, or without steps.
  explicit SessionReplay(const std::string& path);

  const std::string& path() const { return store_->path(); }
  int schema_version() const { return store_->schema_version(); }
  std::int64_t size() const { return std::int64_t(keys_.size()); }
  const std::vector<EpisodeInfo>& episodes() const { return episodes_; }
  /// The timeline position of each episode's first stored step (parallel to episodes();
  /// an episode without steps starts where the next one does).
  const std::vector<std::int64_t>& episode_starts() const { return starts_; }
  /// The episode (index into episodes()) that holds timeline position `position`.
  std::size_t episode_at(std::int64_t position) const;
  StepKey key(std::int64_t position) const { return keys_.at(std::size_t(position)); }
  /// Read one position (clamped to the timeline). Throws SessionError(kCorrupt) naming the step
  /// when its row or its frame is damaged.
  Step seek(std::int64_t position) const;

  /// Frames kept, and the options they were recorded with (every_steps 0 when the file
  /// stored none).
  std::int64_t frame_count() const { return frame_count_; }
  const FrameOptions& frame_options() const { return frame_options_; }
  /// Why a step shows no frame, for the window ("" when the session kept frames).
  std::string no_frames_reason() const;
  /// A value of the file's meta table ("" when absent), e.g. an episode's result as the studio
  /// stores it for its panel of evaluations ("episode_result/N").
  std::string meta(const std::string& key) const { return store_->meta(key); }

  /// The whole file's check (SessionStore::verify: SQLite's integrity_check and every checksum)
  /// on a connection of its own: "ok" or the problems found. Meant for another thread; cancel()
  /// from any thread ends it early (it then returns ""). Reads the whole file.
  class FileCheck {
   public:
    explicit FileCheck(std::string path) : path_(std::move(path)) {}
    std::string run();
    void cancel();

   private:
    std::string path_;
    std::mutex mutex_;
    const SessionStore* store_ = nullptr;  // guarded by mutex_: the store run() reads
    bool cancelled_ = false;               // guarded by mutex_
  };

 private:
  std::unique_ptr<SessionStore> store_;
  std::vector<StepKey> keys_;
  std::vector<EpisodeInfo> episodes_;
  std::vector<std::int64_t> starts_;
  std::int64_t frame_count_ = 0;
  FrameOptions frame_options_;
  bool frame_options_stored_ = false;
};

}  // namespace cubedagger::record
