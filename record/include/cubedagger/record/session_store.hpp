#pragma once
// The session file: an SQLite database holding every control step of a teaching session, the
// episodes' metadata and the policy snapshots (with their optimiser state).
//
// Durability: the file is written in WAL mode with synchronous=NORMAL. A committed transaction
// survives the process being killed at any moment (the WAL lives in the operating system's page
// cache and is replayed on the next open); a power loss or kernel crash may lose the transactions
// of the last moments before it, never the consistency of the file. A cleanly closed file is
// switched back to a single self-contained database (journal_mode=DELETE).
//
// Opening validates before touching anything: a file that is not SQLite, is SQLite but not a
// session, was written by a newer schema, or fails PRAGMA quick_check is refused with a
// SessionError whose message names the file, the problem and the fix, and is left byte for byte
// as it was.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cubedagger/types.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace cubedagger::record {

/// Schema version of the session files this build writes (PRAGMA user_version and meta table).
/// Format 2 added a checksum to every step, episode, policy and meta row, each episode's count and
/// chain of steps, and the row counts (see verify()). Format 3 added the table of camera frames
/// (a downscaled JPEG every N steps, FrameRow). Format 1 files are read, never written; a format-2
/// file opened for recording is upgraded to format 3 in place (the frames table is added, no
/// stored row changes), so that a session recorded before goes on being resumed.
inline constexpr int kSessionSchemaVersion = 3;
/// The oldest format this build records into (upgrading it to kSessionSchemaVersion first).
inline constexpr int kOldestWritableSchemaVersion = 2;
/// The value of meta.format that marks a CubeDAgger session.
inline constexpr const char* kSessionFormat = "cubedagger-session";

enum class SessionErrorKind : std::uint8_t {
  kNotFound = 0,      ///< the file does not exist (read-only open)
  kNotASession = 1,   ///< not SQLite, or SQLite without the session tables
  kCorrupt = 2,       ///< quick_check failed or a stored value is malformed
  kNewerVersion = 3,  ///< written by a newer schema than this build reads
  kReadOnly = 4,      ///< the file or its folder cannot be written
  kDiskFull = 5,      ///< no space left on the device
  kMismatch = 6,      ///< sizes or method differ from what the caller expects
  kIo = 7,            ///< any other I/O or database failure
  kInUse = 8,         ///< another process is recording to the file
  kOlderVersion = 9,  ///< an older format that this build reads but does not write
};
const char* to_string(SessionErrorKind k);

class SessionError : public std::runtime_error {
 public:
  SessionError(SessionErrorKind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  SessionErrorKind kind() const { return kind_; }

 private:
  SessionErrorKind kind_;
};

/// Metadata of one episode. `params_json` holds the method and all its parameters (see
/// session_config.hpp); the sizes tell how to read the step blobs.
struct EpisodeInfo {
  std::int64_t episode = 0;
  std::string task;            ///< task or robot name
  std::string method;          ///< method name (C3, EV1, ..., Agent for deployment)
  std::string mode = "teach";  ///< "teach" (data collection) or "deploy" (agent alone)
  std::string params_json = "{}";
  std::uint64_t seed = 0;
  std::string software_version = CUBEDAGGER_VERSION;
  double start_unix_s = 0;
  double end_unix_s = 0;  ///< 0 while the episode runs
  bool ended = false;
  std::string outcome;  ///< "success", "failure", "truncated", "aborted"; "interrupted"
                        ///< when the recording stopped before the episode ended
  double score = 0;     ///< sum of rewards as reported at the end of the episode
  int state_dim = 0;
  int action_dim = 0;
  int heads = 0;
};

/// One stored step: the engine's record plus what only the loop knows.
struct StepRow {
  StepRecord record;
  double reward = 0;
  bool in_dataset = false;        ///< the step's (s, a) went into the training dataset
  std::int64_t wall_time_ns = 0;  ///< system clock (Unix epoch) when the step was recorded
};

/// The camera frame kept with a step (format 3): the newest camera frame when the step was
/// recorded, downscaled and JPEG-encoded (frame_codec.hpp).
struct FrameRow {
  std::int64_t episode = 0;
  std::int64_t step = 0;
  std::int64_t camera_frame = -1;  ///< the camera's index of the frame (StepRecord::camera_frame)
  int width = 0, height = 0;       ///< pixels of the stored JPEG
  std::vector<std::uint8_t> jpeg;
};

/// A step's place in the session: its episode and its index there.
struct StepKey {
  std::int64_t episode = 0;
  std::int64_t step = 0;
  friend bool operator==(const StepKey&, const StepKey&) = default;
  friend auto operator<=>(const StepKey&, const StepKey&) = default;
};

/// A stored policy snapshot (encode_policy bytes, which carry the optimiser state).
struct PolicySnapshot {
  std::int64_t id = 0;
  std::int64_t episodes = 0;  ///< episodes of training behind it
  std::int64_t policy_version = 0;
  double unix_s = 0;
  std::vector<std::uint8_t> bytes;
};

enum class OpenMode : std::uint8_t {
  kReadOnly = 0,   ///< never writes; the file must exist
  kReadWrite = 1,  ///< creates the file when missing; marks unfinished episodes "interrupted";
                   ///< one writer at a time (a lock on "<file>.lock", kInUse for the second)
};

/// What opening checks besides the header, the format and the session marker.
enum class OpenCheck : std::uint8_t {
  kWholeFile = 0,  ///< PRAGMA quick_check, which reads the whole file (about 1 s for 333 MB)
  /// Read-only opens only: no whole-file check, so that a large session opens at once (the
  /// replay). A damaged page is then reported by the read that reaches it (kCorrupt) and by
  /// verify(), which the replay runs in the background.
  kDeferred = 1,
};

class SessionStore {
 public:
  /// Open (and validate) a session file. Throws SessionError (see the header comment).
  SessionStore(const std::string& path, OpenMode mode, OpenCheck check = OpenCheck::kWholeFile);
  ~SessionStore();
  SessionStore(const SessionStore&) = delete;
  SessionStore& operator=(const SessionStore&) = delete;

  const std::string& path() const { return path_; }
  bool writable() const { return mode_ == OpenMode::kReadWrite; }

  // --- writing (kReadWrite only); every call throws SessionError on failure -------------------
  void begin_transaction();
  void commit();
  /// Undo the open transaction, if any (never throws).
  void rollback() noexcept;
  bool in_transaction() const;

  void put_episode(const EpisodeInfo& info);  ///< insert or replace
  void end_episode(std::int64_t episode, double end_unix_s, const std::string& outcome,
                   double score);
  /// One step; the episode row is created with minimal metadata when it is missing.
  void put_step(const StepRecord& rec, double reward, bool in_dataset, std::int64_t wall_time_ns);
  void put_policy(std::int64_t episodes, std::int64_t policy_version, double unix_s,
                  const std::vector<std::uint8_t>& bytes);
  void set_meta(const std::string& key, const std::string& value);
  /// One camera frame (insert or replace; format 3 files only, which every writable file is).
  void put_frame(const FrameRow& frame);
  /// Write the WAL back into the database file.
  void checkpoint() noexcept;
  /// At a clean close: checkpoint and switch the file back to a single self-contained database
  /// (journal_mode=DELETE). The next read-write open switches it to WAL again.
  void close_clean() noexcept;

  // --- reading --------------------------------------------------------------------------------
  std::string meta(const std::string& key) const;  ///< "" when absent
  std::vector<EpisodeInfo> episodes() const;       ///< ordered by episode index
  std::optional<EpisodeInfo> episode(std::int64_t index) const;
  std::int64_t step_count(std::int64_t episode) const;
  std::int64_t total_steps() const;
  /// The index the next episode should use: one past the largest stored index (0 when empty).
  std::int64_t next_episode() const;
  /// Steps of one episode in order. `fn` receives each row (reused between calls).
  void for_each_step(std::int64_t episode, const std::function<void(const StepRow&)>& fn) const;
  std::vector<StepRow> steps(std::int64_t episode) const;
  /// One step, by its key (a primary-key lookup: O(log n)); nullopt when it is not stored.
  std::optional<StepRow> step(const EpisodeInfo& episode, std::int64_t step) const;
  /// Every stored step's key in order (episode, then step): 16 bytes a step, read from the
  /// primary-key index without touching the rows.
  std::vector<StepKey> step_keys() const;
  /// The newest frame of `key`'s episode at or before its step (nullopt: none; a file before
  /// format 3 has no frames). One index lookup.
  std::optional<FrameRow> frame_at_or_before(const StepKey& key) const;
  /// Frames stored (0 before format 3).
  std::int64_t frame_count() const;
  /// The steps that kept a frame, in order (from the frames' primary-key index).
  std::vector<StepKey> frame_keys() const;
  /// The newest policy snapshot, if any.
  std::optional<PolicySnapshot> latest_policy() const;
  std::int64_t policy_count() const;
  /// PRAGMA integrity_check (or the faster quick_check): "ok" or the first problems found.
  std::string integrity_check(bool quick = false) const;
  /// Everything: integrity_check, then every checksum (each step, episode, policy and meta row),
  /// each episode's count and chain of steps (a deleted or reordered step) and the row counts (a
  /// deleted episode or policy). "ok", or the problems found (the first 10). A format-1 file has
  /// no checksums: its result says so after integrity_check's.
  std::string verify() const;
  /// The file's session format (PRAGMA user_version).
  int schema_version() const { return version_; }
  /// Any thread: make the query this store runs now (verify(), a read) fail with an I/O error
  /// soon (sqlite3_interrupt), e.g. to end a background check early.
  void interrupt() const noexcept;

 private:
  void open_and_validate();
  /// Checks the existing file on a read-only connection, undoing an interrupted write first if
  /// it can; false if the read-only open failed (the read-write open then says why).
  bool validate_read_only(bool& empty_database);
  bool open_read_only();
  /// After check_existing() refused the file: true if an interrupted write was undone (check
  /// again); throws a message naming the fix for a journal or log that cannot be replayed here;
  /// false for any other refusal.
  bool undo_interrupted_write_or_explain(const SessionError& e, int attempt);
  void open_for_writing(bool exists, bool empty_database, bool validated);
  void take_writer_lock();
  [[noreturn]] void refuse_older_format() const;
  void release(bool remove_lock) noexcept;
  bool check_existing();  ///< false for an empty database; throws when the file is refused
  void prepare_for_writing(bool create);
  void create_schema();
  void upgrade_schema();  // format 2 -> 3, inside prepare_for_writing's transaction
  bool has_frames() const { return version_ >= 3; }
  sqlite3_stmt* prepare(const char* sql) const;
  /// Steps a query of one row and one integer column and returns that integer.
  std::int64_t single_integer(sqlite3_stmt* st) const;
  [[noreturn]] void fail(int rc, const std::string& what) const;
  // Per episode written through this connection: its steps' count and CRC chain.
  struct Chain {
    std::int64_t count = 0;
    std::uint32_t chain = 0;
    bool dirty = false;  // its row must be sealed at commit
  };
  Chain& chain_of(std::int64_t episode);
  void seal_episode(std::int64_t episode);  // write count, chain and the row's checksum

  std::string path_;
  OpenMode mode_;
  OpenCheck check_ = OpenCheck::kWholeFile;
  mutable std::atomic<bool> interrupted_{false};  // interrupt(): read by the progress handler
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_step_ = nullptr;
  sqlite3_stmt* insert_episode_stub_ = nullptr;
  int lock_fd_ = -1;  // flock()ed "<path>.lock" while open for writing
  bool closed_clean_ = false;
  int version_ = 0;
  std::map<std::int64_t, Chain> chains_;
  bool counts_dirty_ = false;
};

/// Classify an SQLite result code (and errno) for a file operation into a SessionError with a
/// message naming `path`, what failed and what to do.
SessionError make_session_error(int sqlite_rc, const std::string& path, const std::string& what,
                                const std::string& detail);

}  // namespace cubedagger::record
