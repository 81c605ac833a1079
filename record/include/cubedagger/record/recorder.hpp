#pragma once
// The real-time recorder: the control thread hands every StepRecord to a single-producer
// single-consumer ring of preallocated slots (a copy, no lock, no allocation, no I/O); a writer
// thread commits what has arrived to the session file every batch period (one SQLite transaction
// per batch), so that a crash loses at most the last batch period plus one commit.
//
// When the disk fills up the writer keeps the uncommitted steps in the ring and retries for at
// most `give_up_after_s`; a read-only disk or an I/O error stops it at once. Either way the wait
// is bounded: the recording then STOPS (status().stopped, with the reason, the file and the fix),
// what was committed stays intact, and later steps are counted as not recorded. The control
// thread is never blocked: once the ring is full new steps are dropped and counted, and status()
// says so loudly.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/record/session_store.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger::record {

struct RecorderConfig {
  int state_dim = 0;
  int action_dim = 0;
  int heads = 0;
  /// Ring slots; at 30 Hz the default holds about 2 minutes of steps during a disk stall.
  std::size_t capacity = 4096;
  double batch_period_s = 0.1;  ///< how often the writer commits (SIGKILL loses at most ~this)
  double retry_period_s = 0.5;  ///< pause between attempts while the disk is full
  /// How long a full disk is retried before the recording stops (read-only or I/O errors stop it
  /// at the first failure: waiting does not mend them).
  double give_up_after_s = 10.0;
  /// Camera frames (put_frame) waiting for the writer at most; more are dropped and counted
  /// (a slow disk then loses frames, never steps).
  std::size_t max_pending_frames = 64;
  /// Test hook: called by the writer before every transaction; a SessionError it throws is
  /// handled exactly like one from the disk (fault injection for I/O errors).
  std::function<void()> before_commit;
};

/// What the recorder has done so far (readable from any thread).
struct RecorderStatus {
  bool ok = true;        ///< false while writes fail or after steps were dropped/rejected
  bool stopped = false;  ///< the recording stopped for good (message says why)
  SessionErrorKind stop_kind = SessionErrorKind::kIo;  ///< why, when stopped
  std::string message;         ///< what is wrong and what to do (empty when ok)
  std::uint64_t pushed = 0;    ///< steps accepted into the ring
  std::uint64_t written = 0;   ///< steps committed to the file
  std::uint64_t dropped = 0;   ///< steps lost because the ring was full (disk too slow or failing)
  std::uint64_t rejected = 0;  ///< steps whose sizes differ from the recorder's configuration
  std::uint64_t not_recorded = 0;  ///< steps lost because the recording had stopped
  std::uint64_t pending() const { return pushed - written - (stopped ? lost_at_stop : 0); }
  std::uint64_t lost_at_stop = 0;    ///< steps waiting in memory when the recording stopped
  std::uint64_t frames_written = 0;  ///< camera frames committed
  std::uint64_t frames_dropped = 0;  ///< camera frames lost (too many waiting for the writer)
  std::uint64_t commits = 0;         ///< transactions committed
  std::uint64_t failures = 0;        ///< failed write attempts
  double last_commit_unix_s = 0;
  double max_commit_ms = 0;  ///< slowest transaction so far
};

class Recorder {
 public:
  /// Open (or create) the session file for recording and start the writer thread. Throws
  /// SessionError when the file cannot be opened (see SessionStore).
  Recorder(const std::string& path, const RecorderConfig& config);
  /// Flushes what it can and stops the writer (see close()).
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  const std::string& path() const { return path_; }
  const RecorderConfig& config() const { return config_; }
  /// The episode index a new episode should use (one past the file's last at open).
  std::int64_t first_free_episode() const { return first_free_episode_; }

  // --- control thread (the single producer) ---------------------------------------------------
  /// Copy one step into the ring. Wait-free, allocation-free, no system call besides reading the
  /// clock. `reward` is the environment's reward for the step; `in_dataset` is the `record`
  /// argument given to Engine::step (the step enters the dataset only when it also has an
  /// expert). Returns false when the step was dropped (ring full) or rejected (wrong sizes).
  bool push(const StepRecord& rec, double reward = 0.0, bool in_dataset = true) noexcept;

  /// Episode boundaries and policy snapshots, ordered with the steps. These allocate (call them
  /// between episodes, not inside the control period).
  void begin_episode(const EpisodeInfo& info);
  void end_episode(std::int64_t episode, const std::string& outcome, double score);
  /// Encode the policy (and its optimiser state) here and store it from the writer thread.
  void save_policy(const PolicyFile& file, std::int64_t episodes, std::int64_t policy_version);
  /// A value for the file's meta table (SessionStore::meta), written in order with the steps,
  /// e.g. an episode's hold counts under "episode_holds/N".
  void set_meta(const std::string& key, const std::string& value);

  // --- any thread -----------------------------------------------------------------------------
  /// A kept camera frame (encoded by the caller, off the control thread), committed with the
  /// steps handed over before it. Returns false when it was dropped: config().max_pending_frames
  /// are already waiting, or the recording stopped.
  bool put_frame(FrameRow frame);

  // --- any thread -----------------------------------------------------------------------------
  /// Wait until everything handed over before this call is committed, or `timeout_s` passed.
  /// Returns true when it was committed.
  bool flush(double timeout_s = 5.0);
  RecorderStatus status() const;
  /// Flush (waiting at most `timeout_s` for a failing disk), stop the writer, checkpoint the WAL
  /// into the file. Returns true when nothing was lost. Idempotent.
  bool close(double timeout_s = 5.0);

 private:
  struct Slot {
    StepRecord rec;
    double reward = 0;
    bool in_dataset = false;
    std::int64_t wall_time_ns = 0;
  };
  struct Event {
    enum class Kind : std::uint8_t { kBegin, kEnd, kPolicy, kMeta, kFrame } kind;
    std::uint64_t seq;  // applied once the writer has consumed `seq` ring slots
    EpisodeInfo info;   // kBegin; kEnd uses episode/outcome/score/end_unix_s
    std::vector<std::uint8_t> policy_bytes;
    std::int64_t policy_episodes = 0;
    std::int64_t policy_version = 0;
    std::string meta_key, meta_value;  // kMeta
    FrameRow frame;                    // kFrame
  };

  void writer_main();
  bool write_pending();   // one transaction; false on failure
  void stop_recording();  // writer thread: give up for good (status_ says why)
  void add_event(std::shared_ptr<Event> ev);
  bool sizes_match(const StepRecord& rec) const noexcept;

  std::string path_;
  RecorderConfig config_;
  std::unique_ptr<SessionStore> store_;
  std::int64_t first_free_episode_ = 0;

  std::vector<Slot> slots_;
  // head_: slots written by the producer; tail_: slots committed (released) by the writer.
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};

  std::mutex events_mutex_;
  std::deque<std::shared_ptr<const Event>> events_;  // guarded by events_mutex_
  std::uint64_t events_added_ = 0;                   // guarded by events_mutex_
  std::uint64_t events_applied_ = 0;                 // guarded by events_mutex_
  std::uint64_t last_seq_ = 0;                       // guarded by events_mutex_
  std::size_t frames_pending_ = 0;                   // guarded by events_mutex_
  std::atomic<std::uint64_t> frames_written_{0};
  std::atomic<std::uint64_t> frames_dropped_{0};

  mutable std::mutex status_mutex_;
  RecorderStatus status_;  // guarded by status_mutex_ (counters filled in by status())

  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;   // wakes the writer early (flush, close, events)
  std::condition_variable done_cv_;   // signals flush() waiters after each commit
  bool wake_ = false;                 // guarded by wake_mutex_
  std::atomic<bool> stop_{false};     // close(): commit what is left, then stop
  std::atomic<bool> give_up_{false};  // close() timed out: stop even with a failing disk
  std::atomic<bool> stopped_{false};  // the writer gave up for good (status_.message says why)
  std::atomic<std::uint64_t> not_recorded_{0};
  SessionErrorKind last_error_kind_ = SessionErrorKind::kIo;  // writer thread only
  std::string last_error_;                                    // writer thread only
  bool closed_ = false;
  std::thread writer_;
};

/// Current system time in nanoseconds since the Unix epoch.
std::int64_t unix_time_ns();

}  // namespace cubedagger::record
