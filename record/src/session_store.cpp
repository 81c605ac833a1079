#include "cubedagger/record/session_store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <string_view>

#include "cubedagger/serialization.hpp"

namespace cubedagger::record {
namespace {

// A blob column's bytes (empty for an empty blob or NULL).
std::vector<std::uint8_t> column_bytes(sqlite3_stmt* st, int col) {
  const auto* b = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, col));
  return std::vector<std::uint8_t>(b, b + sqlite3_column_bytes(st, col));
}

constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL, crc INTEGER NOT NULL DEFAULT 0);
CREATE TABLE episodes(
  episode INTEGER PRIMARY KEY,
  task TEXT NOT NULL DEFAULT '',
  method TEXT NOT NULL DEFAULT '',
  mode TEXT NOT NULL DEFAULT 'teach',
  params_json TEXT NOT NULL DEFAULT '{}',
  seed INTEGER NOT NULL DEFAULT 0,
  software_version TEXT NOT NULL DEFAULT '',
  start_unix_s REAL NOT NULL DEFAULT 0,
  end_unix_s REAL NOT NULL DEFAULT 0,
  ended INTEGER NOT NULL DEFAULT 0,
  outcome TEXT NOT NULL DEFAULT '',
  score REAL NOT NULL DEFAULT 0,
  state_dim INTEGER NOT NULL DEFAULT 0,
  action_dim INTEGER NOT NULL DEFAULT 0,
  heads INTEGER NOT NULL DEFAULT 0,
  step_count INTEGER NOT NULL DEFAULT 0,
  step_chain INTEGER NOT NULL DEFAULT 0,
  crc INTEGER NOT NULL DEFAULT 0);
CREATE TABLE steps(
  episode INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_s REAL NOT NULL,
  wall_time_ns INTEGER NOT NULL,
  has_expert INTEGER NOT NULL,
  in_dataset INTEGER NOT NULL,
  source INTEGER NOT NULL,
  mixing_beta REAL NOT NULL,
  gate INTEGER NOT NULL,
  policy_version INTEGER NOT NULL,
  camera_frame INTEGER NOT NULL,
  policy_fault INTEGER NOT NULL,
  reward REAL NOT NULL,
  state BLOB, expert_action BLOB, means BLOB, scales BLOB, noise BLOB, candidates BLOB,
  weights BLOB, rho BLOB, p BLOB, agent_action BLOB, executed BLOB, timings BLOB,
  crc INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY(episode, step));
CREATE TABLE policies(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  episodes INTEGER NOT NULL,
  policy_version INTEGER NOT NULL,
  unix_s REAL NOT NULL,
  bytes BLOB NOT NULL,
  crc INTEGER NOT NULL DEFAULT 0);
)sql";

// Format 3: the camera frames, apart from the steps so that reading steps never pages through
// images. Its primary key is the index a seek uses.
constexpr const char* kFramesTable = R"sql(
CREATE TABLE IF NOT EXISTS frames(
  episode INTEGER NOT NULL,
  step INTEGER NOT NULL,
  camera_frame INTEGER NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  jpeg BLOB NOT NULL,
  crc INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY(episode, step));
)sql";

constexpr const char* kStepSelect =
    "SELECT step, time_s, wall_time_ns, has_expert, in_dataset, source, mixing_beta, gate, "
    "policy_version, camera_frame, policy_fault, reward, state, expert_action, means, scales, "
    "noise, candidates, weights, rho, p, agent_action, executed, timings FROM steps ";

constexpr const char* kInsertStep =
    "INSERT OR REPLACE INTO steps(episode, step, time_s, wall_time_ns, has_expert, in_dataset, "
    "source, mixing_beta, gate, policy_version, camera_frame, policy_fault, reward, state, "
    "expert_action, means, scales, noise, candidates, weights, rho, p, agent_action, executed, "
    "timings, crc) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)";

// The columns of a step in the order its checksum covers them (kInsertStep's, without crc).
constexpr const char* kStepColumns =
    "episode, step, time_s, wall_time_ns, has_expert, in_dataset, source, mixing_beta, gate, "
    "policy_version, camera_frame, policy_fault, reward, state, expert_action, means, scales, "
    "noise, candidates, weights, rho, p, agent_action, executed, timings";
constexpr int kStepColumnCount = 25;
// An episode's checksum covers these (its metadata, the count and chain of its steps).
constexpr const char* kEpisodeChecked =
    "episode, task, method, mode, params_json, seed, software_version, start_unix_s, end_unix_s, "
    "ended, outcome, score, state_dim, action_dim, heads, step_count, step_chain";
constexpr int kEpisodeCheckedCount = 17;

constexpr const char* kEpisodeColumns =
    "episode, task, method, mode, params_json, seed, software_version, start_unix_s, end_unix_s, "
    "ended, outcome, score, state_dim, action_dim, heads";

// RAII for prepared statements.
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt() = default;
  explicit Stmt(sqlite3_stmt* st) : s(st) {}
  ~Stmt() { sqlite3_finalize(s); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  operator sqlite3_stmt*() const { return s; }  // NOLINT
};

std::string column_text(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}

// CRC-32 of a row's values in a canonical form: per value a type tag, then the int64 or double
// (8 bytes, little-endian) or the length (u32) and bytes of a text or blob. The writer feeds the
// values it binds; the checker feeds what SQLite reads back, so any change to a stored value, or
// to its type, changes the checksum.
class RowHash {
 public:
  void integer(std::int64_t v) { add(1, &v, 8); }
  void real(double v) {
    if (v == 0) v = 0.0;  // SQLite stores an integral REAL as an integer: -0.0 reads back as 0.0
    add(2, &v, 8);
  }
  void text(const char* p, std::size_t n) { add_sized(3, p, n); }
  void blob(const void* p, std::size_t n) { add_sized(4, p, n); }
  void null() { add(5, nullptr, 0); }
  /// Column `i` of a result row, as SQLite stores it.
  void column(sqlite3_stmt* s, int i) {
    switch (sqlite3_column_type(s, i)) {
      case SQLITE_INTEGER:
        integer(sqlite3_column_int64(s, i));
        break;
      case SQLITE_FLOAT:
        real(sqlite3_column_double(s, i));
        break;
      case SQLITE_TEXT: {
        const auto* t = sqlite3_column_text(s, i);
        text(reinterpret_cast<const char*>(t), std::size_t(sqlite3_column_bytes(s, i)));
        break;
      }
      case SQLITE_BLOB: {
        const void* b = sqlite3_column_blob(s, i);
        blob(b, std::size_t(sqlite3_column_bytes(s, i)));
        break;
      }
      default:
        null();
    }
  }
  std::uint32_t value() const { return crc_; }

 private:
  void add(std::uint8_t tag, const void* p, std::size_t n) {
    crc_ = crc32(&tag, 1, crc_);
    if (n) crc_ = crc32(p, n, crc_);
  }
  void add_sized(std::uint8_t tag, const void* p, std::size_t n) {
    const auto len = static_cast<std::uint32_t>(n);
    add(tag, &len, 4);
    if (n) crc_ = crc32(p, n, crc_);
  }
  std::uint32_t crc_ = 0;
};

// Vectors are stored as little-endian IEEE floats/doubles. On a little-endian host the in-memory
// representation is already that, so the bytes are bound and read without conversion.
static_assert(std::endian::native == std::endian::little || std::endian::native == std::endian::big,
              "mixed-endian hosts are not supported");

template <typename T>
void bind_array(sqlite3_stmt* s, int index, const T* data, Eigen::Index n,
                std::vector<unsigned char>& scratch) {
  const std::size_t bytes = std::size_t(n) * sizeof(T);
  if constexpr (std::endian::native == std::endian::little) {
    (void)scratch;
    sqlite3_bind_blob(s, index, n ? static_cast<const void*>(data) : "", int(bytes), SQLITE_STATIC);
  } else {
    scratch.resize(bytes);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto* src = reinterpret_cast<const unsigned char*>(data + i);
      for (std::size_t b = 0; b < sizeof(T); ++b)
        scratch[std::size_t(i) * sizeof(T) + b] = src[sizeof(T) - 1 - b];
    }
    sqlite3_bind_blob(s, index, scratch.data(), int(bytes), SQLITE_TRANSIENT);
  }
}

template <typename T>
void read_array(const void* blob, std::size_t bytes, T* out) {
  if (bytes == 0) return;
  std::memcpy(out, blob, bytes);
  if constexpr (std::endian::native == std::endian::big) {
    auto* p = reinterpret_cast<unsigned char*>(out);
    for (std::size_t i = 0; i < bytes / sizeof(T); ++i)
      for (std::size_t b = 0; b < sizeof(T) / 2; ++b)
        std::swap(p[i * sizeof(T) + b], p[i * sizeof(T) + sizeof(T) - 1 - b]);
  }
}

bool file_exists(const std::string& path, bool* is_dir, long long* size) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;
  *is_dir = S_ISDIR(st.st_mode);
  *size = static_cast<long long>(st.st_size);
  return true;
}

std::string folder_of(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// A recording killed in the middle of a write in rollback-journal mode (the switch to WAL when a
// new file is created) leaves a hot journal "<file>-journal" that holds the file's committed
// pages. SQLite undoes such a write when a read-write connection first reads the file; a
// read-only connection reports SQLITE_READONLY_ROLLBACK instead. Undo it here: this puts back
// only what was committed, and the connection never checkpoints a WAL into the file on close.
int undo_interrupted_write(const std::string& path, std::string* detail) {
  sqlite3* db = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc == SQLITE_OK) {
    sqlite3_extended_result_codes(db, 1);
    sqlite3_busy_timeout(db, 5000);
    sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    rc = sqlite3_exec(db, "SELECT count(*) FROM sqlite_master", nullptr, nullptr, nullptr);
  }
  if (rc != SQLITE_OK) *detail = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  sqlite3_close_v2(db);
  return rc;
}

}  // namespace

const char* to_string(SessionErrorKind k) {
  switch (k) {
    case SessionErrorKind::kNotFound:
      return "not found";
    case SessionErrorKind::kNotASession:
      return "not a session";
    case SessionErrorKind::kCorrupt:
      return "corrupt";
    case SessionErrorKind::kNewerVersion:
      return "newer version";
    case SessionErrorKind::kReadOnly:
      return "read-only";
    case SessionErrorKind::kDiskFull:
      return "disk full";
    case SessionErrorKind::kMismatch:
      return "mismatch";
    case SessionErrorKind::kIo:
      return "I/O error";
    case SessionErrorKind::kInUse:
      return "in use";
    case SessionErrorKind::kOlderVersion:
      return "older version";
  }
  return "unknown";
}

SessionError make_session_error(int rc, const std::string& path, const std::string& what,
                                const std::string& detail) {
  const int primary = rc & 0xff;
  const int err = (rc >> 16) & 0xffff;  // errno, when the caller packed one in (see fail())
  const std::string head = what + " '" + path + "'";
  const std::string tail = detail.empty() ? std::string() : " (" + detail + ")";
  if (primary == SQLITE_FULL || err == ENOSPC || err == EDQUOT)
    return SessionError(SessionErrorKind::kDiskFull,
                        head + ": the disk is full" + tail +
                            ". Free some space on that disk or record to another folder; "
                            "everything committed before this point is kept.");
  if (primary == SQLITE_READONLY || primary == SQLITE_PERM || err == EROFS || err == EACCES ||
      err == EPERM)
    return SessionError(SessionErrorKind::kReadOnly,
                        head + ": the file or its folder '" + folder_of(path) + "' is read-only" +
                            tail +
                            ". Choose a writable folder, or make it writable (remount the disk "
                            "read-write, fix its permissions).");
  if (primary == SQLITE_CANTOPEN && err == ENOENT)
    return SessionError(SessionErrorKind::kIo, head + ": the folder '" + folder_of(path) +
                                                   "' does not exist" + tail +
                                                   ". Create it or choose another folder.");
  if (primary == SQLITE_NOTADB)
    return SessionError(SessionErrorKind::kNotASession,
                        head + ": not a CubeDAgger session file (not an SQLite database)" + tail +
                            ". Choose a session file written by CubeDAgger Studio.");
  if (primary == SQLITE_CORRUPT)
    return SessionError(SessionErrorKind::kCorrupt,
                        head + ": the session file is corrupt" + tail +
                            ". It was left untouched; try 'sqlite3 FILE .recover' on a copy.");
  if (primary == SQLITE_IOERR || err == EIO)
    return SessionError(SessionErrorKind::kIo,
                        head + ": the disk reported an I/O error" + tail +
                            ". The disk may be failing: copy the session file to another disk, "
                            "check this one (dmesg, smartctl) and record to another disk; "
                            "everything committed before this point is kept.");
  return SessionError(SessionErrorKind::kIo, head + " failed" + tail + ".");
}

[[noreturn]] void SessionStore::fail(int rc, const std::string& what) const {
  int err = db_ ? sqlite3_system_errno(db_) : 0;
  std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
  if (err != 0) detail += std::string(", ") + std::strerror(err);
  // Only trust errno for I/O-flavoured failures; a constraint error leaves a stale errno behind.
  const int primary = rc & 0xff;
  if (primary != SQLITE_IOERR && primary != SQLITE_CANTOPEN && primary != SQLITE_FULL &&
      primary != SQLITE_READONLY && primary != SQLITE_PERM)
    err = 0;
  throw make_session_error(primary | (err << 16), path_, what, detail);
}

SessionStore::SessionStore(const std::string& path, OpenMode mode, OpenCheck check)
    : path_(path), mode_(mode), check_(check) {
  try {
    open_and_validate();
  } catch (...) {
    release(false);
    throw;
  }
}

namespace {

[[noreturn]] void throw_empty_session(const std::string& path) {
  throw SessionError(SessionErrorKind::kNotASession,
                     "session file '" + path +
                         "' is empty (the recording stopped before its first commit). There is "
                         "nothing to read.");
}

/// Refuses a folder, a missing file to read, and a file that is not an SQLite database, before
/// SQLite sees any of them.
void check_file_kind(const std::string& path, bool read_only, bool exists, bool is_dir,
                     long long size) {
  if (exists && is_dir)
    throw SessionError(SessionErrorKind::kNotASession,
                       "session file '" + path + "' is a folder. Give the path of a file.");
  if (!exists && read_only)
    throw SessionError(SessionErrorKind::kNotFound,
                       "session file '" + path + "' does not exist. Check the path.");
  if (!exists || size <= 0) return;
  char header[16] = {};
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw SessionError(SessionErrorKind::kReadOnly, "cannot read session file '" + path +
                                                        "': " + std::strerror(errno) +
                                                        ". Check its permissions.");
  in.read(header, sizeof header);
  if (in.gcount() != sizeof header || std::memcmp(header, "SQLite format 3", 16) != 0)
    throw SessionError(SessionErrorKind::kNotASession,
                       "'" + path +
                           "' is not a CubeDAgger session file (it is not an SQLite database). "
                           "It was left untouched; choose a session file written by CubeDAgger "
                           "Studio.");
}

/// SQLite reports a failed create by its read-only fallback (ENOENT): ask the folder first.
void check_creatable(const std::string& path) {
  const std::string folder = folder_of(path);
  if (::access(folder.c_str(), F_OK) != 0)
    throw make_session_error(SQLITE_CANTOPEN | (ENOENT << 16), path, "cannot create session file",
                             std::strerror(ENOENT));
  if (::access(folder.c_str(), W_OK) != 0) {
    const int err = errno;
    throw make_session_error(SQLITE_CANTOPEN | (err << 16), path, "cannot create session file",
                             std::strerror(err));
  }
}

}  // namespace

void SessionStore::open_and_validate() {
  bool is_dir = false;
  long long size = 0;
  const bool exists = file_exists(path_, &is_dir, &size);
  const bool read_only = mode_ == OpenMode::kReadOnly;
  check_file_kind(path_, read_only, exists, is_dir, size);

  // Validate on a read-only connection first, so that a file we refuse is never written (a
  // read-write connection could checkpoint a WAL into it on close).
  bool empty_database = !exists || size == 0;
  const bool validated = !empty_database && validate_read_only(empty_database);
  if (validated) {
    if (empty_database && read_only) throw_empty_session(path_);
    if (read_only) return;
    if (!empty_database && version_ < kOldestWritableSchemaVersion) refuse_older_format();
    sqlite3_close_v2(db_);
    db_ = nullptr;
  }
  if (read_only) throw_empty_session(path_);  // only an empty file gets here
  if (!exists) check_creatable(path_);
  open_for_writing(exists, empty_database, validated);
}

bool SessionStore::validate_read_only(bool& empty_database) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!open_read_only()) return false;
    sqlite3_extended_result_codes(db_, 1);
    sqlite3_busy_timeout(db_, 5000);
    // interrupt(): every statement from then on fails, not only the one running.
    sqlite3_progress_handler(
        db_, 10000,
        [](void* self) -> int {
          return static_cast<const SessionStore*>(self)->interrupted_.load() ? 1 : 0;
        },
        this);
    try {
      empty_database = !check_existing();
    } catch (const SessionError& e) {
      if (undo_interrupted_write_or_explain(e, attempt)) continue;  // validate again
      throw;
    }
    return true;
  }
  return false;
}

bool SessionStore::open_read_only() {
  int rc =
      sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc == SQLITE_OK) return true;
  sqlite3_close_v2(db_);
  db_ = nullptr;
  if (mode_ != OpenMode::kReadOnly) return false;  // the read-write open will say why
  // A crashed WAL file in a folder we cannot write may not open read-only the usual way: read it
  // as immutable (the unreadable WAL is then ignored).
  const std::string uri = "file:" + path_ + "?immutable=1";
  rc = sqlite3_open_v2(uri.c_str(), &db_,
                       SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) fail(rc, "cannot open session file");
  return true;
}

bool SessionStore::undo_interrupted_write_or_explain(const SessionError& e, int attempt) {
  const std::string& path = path_;
  const bool hot_journal =
      sqlite3_extended_errcode(db_) == SQLITE_READONLY_ROLLBACK ||
      (e.kind() == SessionErrorKind::kReadOnly && ::access((path + "-journal").c_str(), F_OK) == 0);
  const std::string folder = folder_of(path);
  if (hot_journal) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    std::string detail;
    if (attempt == 0 && ::access(folder.c_str(), W_OK) == 0 && ::access(path.c_str(), W_OK) == 0) {
      const int undo = undo_interrupted_write(path, &detail);
      if (undo == SQLITE_OK) return true;
      throw make_session_error(undo, path, "cannot undo the interrupted write in session file",
                               detail);
    }
    throw SessionError(SessionErrorKind::kReadOnly,
                       "session file '" + path +
                           "' holds an unfinished write of an interrupted recording in '" + path +
                           "-journal', and the file or its folder '" + folder +
                           "' is read-only, so SQLite cannot undo that write there. Copy the "
                           "file together with its -journal file to a writable folder and open "
                           "the copy (or make the folder writable); nothing was changed.");
  }
  // A crashed recording's log (-wal) without its index (-shm) in a folder that cannot be
  // written: SQLite cannot build the index there, and reading without the log would lose the
  // last commits. Say so instead of SQLite's "unable to open".
  if (e.kind() != SessionErrorKind::kCorrupt && ::access((path + "-wal").c_str(), F_OK) == 0 &&
      ::access((path + "-shm").c_str(), F_OK) != 0 && ::access(folder.c_str(), W_OK) != 0)
    throw SessionError(SessionErrorKind::kReadOnly,
                       "session file '" + path +
                           "' holds the last commits of an interrupted recording in '" + path +
                           "-wal', and its folder '" + folder +
                           "' is read-only, so SQLite cannot open that log there. Copy the file "
                           "together with its -wal file to a writable folder and open the copy "
                           "(or make the folder writable); nothing was changed.");
  return false;
}

void SessionStore::open_for_writing(bool exists, bool empty_database, bool validated) {
  take_writer_lock();
  int rc =
      sqlite3_open_v2(path_.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) fail(rc, exists ? "cannot open session file" : "cannot create session file");
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, 5000);
  if (sqlite3_db_readonly(db_, "main") == 1)
    throw make_session_error(SQLITE_READONLY, path_, "cannot record to session file", "");
  if (!empty_database && !validated) empty_database = !check_existing();
  if (!empty_database && version_ < kOldestWritableSchemaVersion) refuse_older_format();
  if (empty_database) version_ = kSessionSchemaVersion;
  prepare_for_writing(empty_database);
}

SessionStore::~SessionStore() { release(closed_clean_); }

void SessionStore::release(bool remove_lock) noexcept {
  sqlite3_finalize(insert_step_);
  sqlite3_finalize(insert_episode_stub_);
  insert_step_ = insert_episode_stub_ = nullptr;
  if (db_) sqlite3_close_v2(db_);
  db_ = nullptr;
  if (lock_fd_ >= 0) {
    // Unlink while still holding the lock; a later writer creates a fresh lock file.
    if (remove_lock) ::unlink((path_ + ".lock").c_str());
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
}

void SessionStore::refuse_older_format() const {
  throw SessionError(
      SessionErrorKind::kOlderVersion,
      "session file '" + path_ + "' is in session format " + std::to_string(version_) +
          ", which has no checksums; this build (" CUBEDAGGER_VERSION
          ") reads it (inspect, replay, export) but records only in formats " +
          std::to_string(kOldestWritableSchemaVersion) + " to " +
          std::to_string(kSessionSchemaVersion) +
          ". Record to a new session file; to carry its data over, export it and import the "
          "export ('cubedagger export FILE OUT.hdf5', then 'cubedagger import OUT.hdf5 NEW'). The "
          "file was left untouched.");
}

void SessionStore::take_writer_lock() {
  // One writer per session file: an advisory flock() on "<file>.lock", released by the kernel
  // when the process dies, so a crash never leaves a stale lock. (A lock on the database file
  // itself would interfere with SQLite's own POSIX locks.)
  const std::string lock_path = path_ + ".lock";
  for (int attempt = 0; attempt < 3; ++attempt) {
    int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int err = errno;
      throw make_session_error(SQLITE_CANTOPEN | (err << 16), path_,
                               "cannot record to session file", std::strerror(err));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {};
      const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      ::close(fd);
      const std::string pid = n > 0 ? std::string(buf, std::size_t(n)) : std::string("?");
      throw SessionError(SessionErrorKind::kInUse,
                         "session file '" + path_ + "' is being recorded by another process (pid " +
                             pid + "). Stop the recording there first, or record to another file.");
    }
    // The holder may have unlinked the file between our open and our lock: lock the current one.
    struct stat by_fd {
    }, by_path{};
    if (::fstat(fd, &by_fd) == 0 && ::stat(lock_path.c_str(), &by_path) == 0 &&
        by_fd.st_ino == by_path.st_ino && by_fd.st_dev == by_path.st_dev) {
      const std::string pid = std::to_string(::getpid());
      if (::ftruncate(fd, 0) == 0) (void)::pwrite(fd, pid.data(), pid.size(), 0);
      lock_fd_ = fd;
      return;
    }
    ::close(fd);
  }
  throw SessionError(SessionErrorKind::kInUse, "session file '" + path_ +
                                                   "': its lock file keeps changing; another "
                                                   "process is opening and closing it.");
}

sqlite3_stmt* SessionStore::prepare(const char* sql) const {
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db_, sql, -1, &st, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_finalize(st);
    const int primary = rc & 0xff;
    if (primary == SQLITE_ERROR)  // e.g. "no such table": the file is SQLite but not a session
      throw SessionError(SessionErrorKind::kNotASession,
                         "'" + path_ + "' is an SQLite database but not a CubeDAgger session (" +
                             sqlite3_errmsg(db_) + "). It was left untouched.");
    fail(rc, "cannot read session file");
  }
  return st;
}

std::int64_t SessionStore::single_integer(sqlite3_stmt* st) const {
  const int rc = sqlite3_step(st);
  if (rc != SQLITE_ROW) fail(rc, "cannot read session file");
  return sqlite3_column_int64(st, 0);
}

bool SessionStore::check_existing() {
  int tables = 0;
  {
    Stmt st(prepare("SELECT count(*) FROM sqlite_master"));
    tables = static_cast<int>(single_integer(st));
  }
  if (tables == 0) return false;  // an empty database: a crash before the schema was committed
  int version = 0;
  {
    Stmt st(prepare("PRAGMA user_version"));
    version = static_cast<int>(single_integer(st));
  }
  version_ = version;
  if (version > kSessionSchemaVersion) {
    std::string writer;
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT value FROM meta WHERE key='software_version'", -1, &st,
                           nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      writer = column_text(st, 0);
    sqlite3_finalize(st);
    throw SessionError(SessionErrorKind::kNewerVersion,
                       "session file '" + path_ + "' was written by a newer CubeDAgger Studio" +
                           (writer.empty() ? std::string() : " (" + writer + ")") +
                           " in session format " + std::to_string(version) +
                           "; this build (" CUBEDAGGER_VERSION ") reads formats up to " +
                           std::to_string(kSessionSchemaVersion) +
                           ". Upgrade CubeDAgger Studio to open it; the file was left untouched.");
  }
  std::string format;
  {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, "SELECT value FROM meta WHERE key='format'", -1, &st, nullptr) ==
            SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      format = column_text(st, 0);
    sqlite3_finalize(st);
  }
  if (format != kSessionFormat) {
    // Tell a damaged session apart from somebody else's database.
    std::string check = integrity_check(true);
    if (check != "ok")
      throw SessionError(SessionErrorKind::kCorrupt,
                         "session file '" + path_ + "' is corrupt (" + check +
                             "). It was left untouched; try 'sqlite3 FILE .recover' on a copy.");
    throw SessionError(SessionErrorKind::kNotASession,
                       "'" + path_ +
                           "' is an SQLite database but not a CubeDAgger session (it has no "
                           "session marker). It was left untouched; choose a session file.");
  }
  if (version < 1)
    throw SessionError(SessionErrorKind::kCorrupt,
                       "session file '" + path_ +
                           "' has no schema version; it is damaged. It was left untouched.");
  // A read-only open that defers the whole-file check leaves damage to the reads that reach it
  // (SQLite reports a malformed page as SQLITE_CORRUPT) and to verify().
  if (mode_ == OpenMode::kReadOnly && check_ == OpenCheck::kDeferred) return true;
  std::string check = integrity_check(true);
  if (check != "ok")
    throw SessionError(SessionErrorKind::kCorrupt,
                       "session file '" + path_ + "' is corrupt (" + check +
                           "). It was left untouched; try 'sqlite3 FILE .recover' on a copy.");
  return true;
}

void SessionStore::prepare_for_writing(bool create) {
  if (create) {
    create_schema();
  } else {
    // Existing session: WAL for recording, and close the episodes that a crash left open.
    char* err = nullptr;
    int rc = sqlite3_exec(db_, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;", nullptr,
                          nullptr, &err);
    sqlite3_free(err);
    if (rc != SQLITE_OK) fail(rc, "cannot record to session file");
    begin_transaction();
    {
      Stmt open_episodes(prepare("SELECT episode FROM episodes WHERE ended=0"));
      while ((rc = sqlite3_step(open_episodes)) == SQLITE_ROW)
        chain_of(sqlite3_column_int64(open_episodes, 0)).dirty = true;
      if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
    }
    if (version_ < kSessionSchemaVersion) upgrade_schema();
    rc = sqlite3_exec(db_,
                      "UPDATE episodes SET ended=1, outcome='interrupted', end_unix_s=coalesce("
                      "(SELECT max(wall_time_ns) FROM steps WHERE steps.episode=episodes.episode)"
                      "/1e9, start_unix_s) WHERE ended=0",
                      nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) {
      rollback();
      fail(rc, "cannot record to session file");
    }
    set_meta("last_opened_by", CUBEDAGGER_VERSION);
    commit();
  }
  insert_step_ = prepare(kInsertStep);
  insert_episode_stub_ = prepare(
      "INSERT OR IGNORE INTO episodes(episode, software_version, start_unix_s, state_dim, "
      "action_dim, heads) VALUES (?,?,?,?,?,?)");
}

void SessionStore::upgrade_schema() {
  // Format 2 -> 3 adds the frames table; no stored row changes, so every checksum stays valid.
  // Inside the caller's transaction: a crash leaves the file in format 2, whole.
  int rc = sqlite3_exec(db_, kFramesTable, nullptr, nullptr, nullptr);
  if (rc == SQLITE_OK)
    rc = sqlite3_exec(db_, ("PRAGMA user_version=" + std::to_string(kSessionSchemaVersion)).c_str(),
                      nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) {
    rollback();
    fail(rc, "cannot upgrade session file to format " + std::to_string(kSessionSchemaVersion));
  }
  set_meta("upgraded_from_format", std::to_string(version_));
  set_meta("schema_version", std::to_string(kSessionSchemaVersion));
  version_ = kSessionSchemaVersion;
  counts_dirty_ = true;  // frames_rows
}

void SessionStore::create_schema() {
  char* err = nullptr;
  int rc = sqlite3_exec(db_, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;", nullptr,
                        nullptr, &err);
  sqlite3_free(err);
  if (rc != SQLITE_OK) fail(rc, "cannot create session file");
  begin_transaction();
  rc = sqlite3_exec(db_, kSchema, nullptr, nullptr, nullptr);
  if (rc == SQLITE_OK) rc = sqlite3_exec(db_, kFramesTable, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) {
    rollback();
    fail(rc, "cannot create session file");
  }
  rc = sqlite3_exec(db_, ("PRAGMA user_version=" + std::to_string(kSessionSchemaVersion)).c_str(),
                    nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) {
    rollback();
    fail(rc, "cannot create session file");
  }
  counts_dirty_ = true;  // the row counts are part of what verify() checks
  set_meta("format", kSessionFormat);
  set_meta("schema_version", std::to_string(kSessionSchemaVersion));
  set_meta("software_version", CUBEDAGGER_VERSION);
  commit();
}

void SessionStore::begin_transaction() {
  int rc = sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) fail(rc, "cannot write to session file");
}

void SessionStore::commit() {
  // Seal what changed: each touched episode's row (its steps' count and chain, its checksum) and
  // the file's row counts, so that a deleted episode or policy is found too.
  for (auto& [episode, c] : chains_) {
    if (!c.dirty) continue;
    seal_episode(episode);
    c.dirty = false;
  }
  if (counts_dirty_) {
    for (const char* table : {"episodes", "policies", "frames"}) {
      if (std::string_view(table) == "frames" && !has_frames()) continue;
      Stmt st(prepare((std::string("SELECT count(*) FROM ") + table).c_str()));
      set_meta(std::string(table) + "_rows", std::to_string(single_integer(st)));
    }
    counts_dirty_ = false;
  }
  int rc = sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) {
    chains_.clear();  // the database kept its previous state: read the chains again
    counts_dirty_ = true;
    fail(rc, "cannot write to session file");
  }
}

void SessionStore::rollback() noexcept {
  if (db_ && !sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  chains_.clear();
  counts_dirty_ = true;
}

void SessionStore::interrupt() const noexcept {
  interrupted_.store(true);
  if (db_) sqlite3_interrupt(db_);
}

bool SessionStore::in_transaction() const { return db_ && !sqlite3_get_autocommit(db_); }

void SessionStore::set_meta(const std::string& key, const std::string& value) {
  Stmt st(prepare("INSERT OR REPLACE INTO meta(key, value, crc) VALUES (?, ?, ?)"));
  sqlite3_bind_text(st, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, value.c_str(), -1, SQLITE_TRANSIENT);
  RowHash h;
  h.text(key.data(), key.size());
  h.text(value.data(), value.size());
  sqlite3_bind_int64(st, 3, h.value());
  int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
}

std::string SessionStore::meta(const std::string& key) const {
  Stmt st(prepare("SELECT value FROM meta WHERE key = ?"));
  sqlite3_bind_text(st, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) return column_text(st, 0);
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return {};
}

void SessionStore::put_episode(const EpisodeInfo& e) {
  chain_of(e.episode).dirty = true;  // keeps its steps' count and chain across the replace
  counts_dirty_ = true;
  Stmt st(prepare(
      "INSERT OR REPLACE INTO episodes(episode, task, method, mode, params_json, seed, "
      "software_version, start_unix_s, end_unix_s, ended, outcome, score, state_dim, action_dim, "
      "heads) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)"));
  sqlite3_bind_int64(st, 1, e.episode);
  sqlite3_bind_text(st, 2, e.task.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 3, e.method.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 4, e.mode.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 5, e.params_json.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 6, static_cast<sqlite3_int64>(e.seed));
  sqlite3_bind_text(st, 7, e.software_version.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(st, 8, e.start_unix_s);
  sqlite3_bind_double(st, 9, e.end_unix_s);
  sqlite3_bind_int(st, 10, e.ended ? 1 : 0);
  sqlite3_bind_text(st, 11, e.outcome.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(st, 12, e.score);
  sqlite3_bind_int(st, 13, e.state_dim);
  sqlite3_bind_int(st, 14, e.action_dim);
  sqlite3_bind_int(st, 15, e.heads);
  int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
}

void SessionStore::end_episode(std::int64_t episode, double end_unix_s, const std::string& outcome,
                               double score) {
  chain_of(episode).dirty = true;
  Stmt st(prepare("UPDATE episodes SET ended=1, end_unix_s=?, outcome=?, score=? WHERE episode=?"));
  sqlite3_bind_double(st, 1, end_unix_s);
  sqlite3_bind_text(st, 2, outcome.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(st, 3, score);
  sqlite3_bind_int64(st, 4, episode);
  int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
}

void SessionStore::put_step(const StepRecord& r, double reward, bool in_dataset,
                            std::int64_t wall_time_ns) {
  if (!insert_step_)
    throw SessionError(SessionErrorKind::kReadOnly,
                       "session file '" + path_ + "' was opened read-only; it cannot be written.");
  // The episode row, when the caller did not write one (steps never go unattributed).
  sqlite3_stmt* stub = insert_episode_stub_;
  sqlite3_reset(stub);
  sqlite3_bind_int64(stub, 1, r.episode);
  sqlite3_bind_text(stub, 2, CUBEDAGGER_VERSION, -1, SQLITE_STATIC);
  sqlite3_bind_double(stub, 3, double(wall_time_ns) * 1e-9);
  sqlite3_bind_int(stub, 4, int(r.state.size()));
  sqlite3_bind_int(stub, 5, int(r.executed.size()));
  sqlite3_bind_int(stub, 6, int(r.means.rows()));
  int rc = sqlite3_step(stub);
  sqlite3_reset(stub);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  if (sqlite3_changes(db_) > 0) counts_dirty_ = true;  // a new episode row

  static thread_local std::vector<unsigned char> scratch[12];
  sqlite3_stmt* s = insert_step_;
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, r.episode);
  sqlite3_bind_int64(s, 2, r.step);
  sqlite3_bind_double(s, 3, r.time_s);
  sqlite3_bind_int64(s, 4, wall_time_ns);
  sqlite3_bind_int(s, 5, r.has_expert ? 1 : 0);
  sqlite3_bind_int(s, 6, in_dataset ? 1 : 0);
  sqlite3_bind_int(s, 7, int(r.source));
  sqlite3_bind_double(s, 8, r.mixing_beta);
  sqlite3_bind_int(s, 9, r.gate ? 1 : 0);
  sqlite3_bind_int64(s, 10, r.policy_version);
  sqlite3_bind_int64(s, 11, r.camera_frame);
  sqlite3_bind_int(s, 12, r.policy_fault ? 1 : 0);
  sqlite3_bind_double(s, 13, reward);
  bind_array(s, 14, r.state.data(), r.state.size(), scratch[0]);
  bind_array(s, 15, r.expert_action.data(), r.expert_action.size(), scratch[1]);
  bind_array(s, 16, r.means.data(), r.means.size(), scratch[2]);
  bind_array(s, 17, r.scales.data(), r.scales.size(), scratch[3]);
  bind_array(s, 18, r.noise.data(), r.noise.size(), scratch[4]);
  bind_array(s, 19, r.candidates.data(), r.candidates.size(), scratch[5]);
  bind_array(s, 20, r.weights.data(), r.weights.size(), scratch[6]);
  bind_array(s, 21, r.rho.data(), r.rho.size(), scratch[7]);
  bind_array(s, 22, r.p.data(), r.p.size(), scratch[8]);
  bind_array(s, 23, r.agent_action.data(), r.agent_action.size(), scratch[9]);
  bind_array(s, 24, r.executed.data(), r.executed.size(), scratch[10]);
  const double timings[4] = {r.timings.policy_us, r.timings.noise_us, r.timings.decision_us,
                             r.timings.total_us};
  bind_array(s, 25, timings, 4, scratch[11]);
  // The step's checksum, over exactly what was bound (little-endian host: the arrays' bytes).
  RowHash h;
  h.integer(r.episode);
  h.integer(r.step);
  h.real(r.time_s);
  h.integer(wall_time_ns);
  h.integer(r.has_expert ? 1 : 0);
  h.integer(in_dataset ? 1 : 0);
  h.integer(int(r.source));
  h.real(r.mixing_beta);
  h.integer(r.gate ? 1 : 0);
  h.integer(r.policy_version);
  h.integer(r.camera_frame);
  h.integer(r.policy_fault ? 1 : 0);
  h.real(reward);
  auto hash_array = [&](const auto* data, Eigen::Index n, const std::vector<unsigned char>& sc) {
    if constexpr (std::endian::native == std::endian::little)
      h.blob(data, std::size_t(n) * sizeof(*data));
    else
      h.blob(sc.data(), sc.size());
  };
  hash_array(r.state.data(), r.state.size(), scratch[0]);
  hash_array(r.expert_action.data(), r.expert_action.size(), scratch[1]);
  hash_array(r.means.data(), r.means.size(), scratch[2]);
  hash_array(r.scales.data(), r.scales.size(), scratch[3]);
  hash_array(r.noise.data(), r.noise.size(), scratch[4]);
  hash_array(r.candidates.data(), r.candidates.size(), scratch[5]);
  hash_array(r.weights.data(), r.weights.size(), scratch[6]);
  hash_array(r.rho.data(), r.rho.size(), scratch[7]);
  hash_array(r.p.data(), r.p.size(), scratch[8]);
  hash_array(r.agent_action.data(), r.agent_action.size(), scratch[9]);
  hash_array(r.executed.data(), r.executed.size(), scratch[10]);
  hash_array(timings, 4, scratch[11]);
  sqlite3_bind_int64(s, 26, h.value());
  rc = sqlite3_step(s);
  sqlite3_reset(s);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  // The episode's count and chain of steps (written to its row at commit).
  Chain& c = chain_of(r.episode);
  c.chain = crc32(&c.chain, sizeof c.chain, h.value());
  ++c.count;
  c.dirty = true;
}

SessionStore::Chain& SessionStore::chain_of(std::int64_t episode) {
  auto it = chains_.find(episode);
  if (it != chains_.end()) return it->second;
  Chain c;
  Stmt st(prepare("SELECT step_count, step_chain FROM episodes WHERE episode = ?"));
  sqlite3_bind_int64(st, 1, episode);
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) {
    c.count = sqlite3_column_int64(st, 0);
    c.chain = static_cast<std::uint32_t>(sqlite3_column_int64(st, 1));
  } else if (rc != SQLITE_DONE) {
    fail(rc, "cannot read session file");
  }
  return chains_.emplace(episode, c).first->second;
}

void SessionStore::seal_episode(std::int64_t episode) {
  const Chain& c = chain_of(episode);
  {
    Stmt st(prepare("UPDATE episodes SET step_count = ?, step_chain = ? WHERE episode = ?"));
    sqlite3_bind_int64(st, 1, c.count);
    sqlite3_bind_int64(st, 2, c.chain);
    sqlite3_bind_int64(st, 3, episode);
    const int rc = sqlite3_step(st);
    if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  }
  std::uint32_t crc = 0;
  {
    Stmt st(prepare(
        (std::string("SELECT ") + kEpisodeChecked + " FROM episodes WHERE episode = ?").c_str()));
    sqlite3_bind_int64(st, 1, episode);
    const int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) return;
    if (rc != SQLITE_ROW) fail(rc, "cannot read session file");
    RowHash h;
    for (int i = 0; i < kEpisodeCheckedCount; ++i) h.column(st, i);
    crc = h.value();
  }
  Stmt st(prepare("UPDATE episodes SET crc = ? WHERE episode = ?"));
  sqlite3_bind_int64(st, 1, crc);
  sqlite3_bind_int64(st, 2, episode);
  const int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
}

void SessionStore::put_policy(std::int64_t episodes, std::int64_t policy_version, double unix_s,
                              const std::vector<std::uint8_t>& bytes) {
  Stmt st(
      prepare("INSERT INTO policies(episodes, policy_version, unix_s, bytes) VALUES (?,?,?,?)"));
  sqlite3_bind_int64(st, 1, episodes);
  sqlite3_bind_int64(st, 2, policy_version);
  sqlite3_bind_double(st, 3, unix_s);
  sqlite3_bind_blob64(st, 4, bytes.empty() ? static_cast<const void*>("") : bytes.data(),
                      bytes.size(), SQLITE_STATIC);
  int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  RowHash h;
  h.integer(sqlite3_last_insert_rowid(db_));
  h.integer(episodes);
  h.integer(policy_version);
  h.real(unix_s);
  h.blob(bytes.data(), bytes.size());
  Stmt up(prepare("UPDATE policies SET crc = ? WHERE id = ?"));
  sqlite3_bind_int64(up, 1, h.value());
  sqlite3_bind_int64(up, 2, sqlite3_last_insert_rowid(db_));
  rc = sqlite3_step(up);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  counts_dirty_ = true;
}

void SessionStore::checkpoint() noexcept {
  if (!db_ || mode_ != OpenMode::kReadWrite) return;
  sqlite3_exec(db_, "PRAGMA wal_checkpoint(TRUNCATE)", nullptr, nullptr, nullptr);
}

void SessionStore::close_clean() noexcept {
  if (!db_ || mode_ != OpenMode::kReadWrite) return;
  sqlite3_finalize(insert_step_);
  sqlite3_finalize(insert_episode_stub_);
  insert_step_ = insert_episode_stub_ = nullptr;
  sqlite3_exec(db_, "PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode=DELETE;", nullptr,
               nullptr, nullptr);
  closed_clean_ = true;
}

namespace {

EpisodeInfo read_episode_row(sqlite3_stmt* s) {
  EpisodeInfo e;
  e.episode = sqlite3_column_int64(s, 0);
  e.task = column_text(s, 1);
  e.method = column_text(s, 2);
  e.mode = column_text(s, 3);
  e.params_json = column_text(s, 4);
  e.seed = static_cast<std::uint64_t>(sqlite3_column_int64(s, 5));
  e.software_version = column_text(s, 6);
  e.start_unix_s = sqlite3_column_double(s, 7);
  e.end_unix_s = sqlite3_column_double(s, 8);
  e.ended = sqlite3_column_int(s, 9) != 0;
  e.outcome = column_text(s, 10);
  e.score = sqlite3_column_double(s, 11);
  e.state_dim = sqlite3_column_int(s, 12);
  e.action_dim = sqlite3_column_int(s, 13);
  e.heads = sqlite3_column_int(s, 14);
  return e;
}

}  // namespace

std::vector<EpisodeInfo> SessionStore::episodes() const {
  Stmt st(prepare(
      (std::string("SELECT ") + kEpisodeColumns + " FROM episodes ORDER BY episode").c_str()));
  std::vector<EpisodeInfo> out;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) out.push_back(read_episode_row(st));
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return out;
}

std::optional<EpisodeInfo> SessionStore::episode(std::int64_t index) const {
  Stmt st(prepare(
      (std::string("SELECT ") + kEpisodeColumns + " FROM episodes WHERE episode = ?").c_str()));
  sqlite3_bind_int64(st, 1, index);
  int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) return read_episode_row(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return std::nullopt;
}

std::int64_t SessionStore::step_count(std::int64_t episode) const {
  Stmt st(prepare("SELECT count(*) FROM steps WHERE episode = ?"));
  sqlite3_bind_int64(st, 1, episode);
  return single_integer(st);
}

std::int64_t SessionStore::total_steps() const {
  Stmt st(prepare("SELECT count(*) FROM steps"));
  return single_integer(st);
}

std::int64_t SessionStore::next_episode() const {
  Stmt st(
      prepare("SELECT max(coalesce((SELECT max(episode) FROM episodes), -1), "
              "coalesce((SELECT max(episode) FROM steps), -1)) + 1"));
  return single_integer(st);
}

namespace {

// Reads the columns of kStepSelect into `row` (sized for the episode), checking every blob's size.
void read_step_columns(sqlite3_stmt* st, std::int64_t episode, const EpisodeInfo& info,
                       const std::string& path, StepRow& row) {
  const int S = info.state_dim, A = info.action_dim, K = info.heads;
  StepRecord& r = row.record;
  auto corrupt = [&](const char* column, int got, std::size_t want) {
    throw SessionError(SessionErrorKind::kCorrupt,
                       "session file '" + path + "': step " + std::to_string(r.step) +
                           " of episode " + std::to_string(episode) + " has " +
                           std::to_string(got) + " bytes in '" + column + "', expected " +
                           std::to_string(want) +
                           ". The file is damaged or was not written by "
                           "CubeDAgger Studio.");
  };
  r.episode = episode;
  r.step = sqlite3_column_int64(st, 0);
  r.time_s = sqlite3_column_double(st, 1);
  row.wall_time_ns = sqlite3_column_int64(st, 2);
  r.has_expert = sqlite3_column_int(st, 3) != 0;
  row.in_dataset = sqlite3_column_int(st, 4) != 0;
  int source = sqlite3_column_int(st, 5);
  if (source < 0 || source > 3) corrupt("source", source, 0);
  r.source = static_cast<ActionSource>(source);
  r.mixing_beta = sqlite3_column_double(st, 6);
  r.gate = sqlite3_column_int(st, 7) != 0;
  r.policy_version = sqlite3_column_int64(st, 8);
  r.camera_frame = sqlite3_column_int64(st, 9);
  r.policy_fault = sqlite3_column_int(st, 10) != 0;
  row.reward = sqlite3_column_double(st, 11);
  auto take = [&](int col, const char* name, auto* out, std::size_t count, bool may_be_empty) {
    using T = std::remove_pointer_t<decltype(out)>;
    const void* blob = sqlite3_column_blob(st, col);
    int bytes = sqlite3_column_bytes(st, col);
    if (bytes == 0 && may_be_empty) {
      for (std::size_t i = 0; i < count; ++i) out[i] = T(0);
      return;
    }
    if (std::size_t(bytes) != count * sizeof(T)) corrupt(name, bytes, count * sizeof(T));
    read_array(blob, std::size_t(bytes), out);
  };
  const std::size_t KA = std::size_t(K) * std::size_t(A);
  take(12, "state", r.state.data(), std::size_t(S), false);
  take(13, "expert_action", r.expert_action.data(), std::size_t(A), true);
  take(14, "means", r.means.data(), KA, true);
  take(15, "scales", r.scales.data(), KA, true);
  take(16, "noise", r.noise.data(), KA, true);
  take(17, "candidates", r.candidates.data(), KA, true);
  take(18, "weights", r.weights.data(), std::size_t(K + 1), true);
  take(19, "rho", r.rho.data(), std::size_t(A), true);
  take(20, "p", r.p.data(), std::size_t(A), true);
  take(21, "agent_action", r.agent_action.data(), std::size_t(A), true);
  take(22, "executed", r.executed.data(), std::size_t(A), false);
  double timings[4] = {0, 0, 0, 0};
  take(23, "timings", timings, 4, true);
  r.timings.policy_us = timings[0];
  r.timings.noise_us = timings[1];
  r.timings.decision_us = timings[2];
  r.timings.total_us = timings[3];
}

}  // namespace

void SessionStore::for_each_step(std::int64_t episode,
                                 const std::function<void(const StepRow&)>& fn) const {
  auto info = this->episode(episode);
  if (!info)
    throw SessionError(SessionErrorKind::kMismatch,
                       "session file '" + path_ + "' has no episode " + std::to_string(episode) +
                           ". Run 'cubedagger inspect' to list its episodes.");
  Stmt st(prepare((std::string(kStepSelect) + "WHERE episode = ? ORDER BY step").c_str()));
  sqlite3_bind_int64(st, 1, episode);
  StepRow row;
  row.record.resize(info->heads, info->action_dim, info->state_dim);
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    read_step_columns(st, episode, *info, path_, row);
    fn(row);
  }
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
}

std::optional<StepRow> SessionStore::step(const EpisodeInfo& info, std::int64_t step) const {
  Stmt st(prepare((std::string(kStepSelect) + "WHERE episode = ? AND step = ?").c_str()));
  sqlite3_bind_int64(st, 1, info.episode);
  sqlite3_bind_int64(st, 2, step);
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) fail(rc, "cannot read session file");
  StepRow row;
  row.record.resize(info.heads, info.action_dim, info.state_dim);
  read_step_columns(st, info.episode, info, path_, row);
  return row;
}

std::vector<StepKey> SessionStore::step_keys() const {
  Stmt st(prepare("SELECT episode, step FROM steps ORDER BY episode, step"));
  std::vector<StepKey> out;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st, 0), sqlite3_column_int64(st, 1)});
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return out;
}

void SessionStore::put_frame(const FrameRow& f) {
  if (!insert_step_)
    throw SessionError(SessionErrorKind::kReadOnly,
                       "session file '" + path_ + "' was opened read-only; it cannot be written.");
  RowHash h;
  h.integer(f.episode);
  h.integer(f.step);
  h.integer(f.camera_frame);
  h.integer(f.width);
  h.integer(f.height);
  h.blob(f.jpeg.data(), f.jpeg.size());
  Stmt st(
      prepare("INSERT OR REPLACE INTO frames(episode, step, camera_frame, width, height, jpeg, "
              "crc) VALUES (?,?,?,?,?,?,?)"));
  sqlite3_bind_int64(st, 1, f.episode);
  sqlite3_bind_int64(st, 2, f.step);
  sqlite3_bind_int64(st, 3, f.camera_frame);
  sqlite3_bind_int(st, 4, f.width);
  sqlite3_bind_int(st, 5, f.height);
  sqlite3_bind_blob64(st, 6, f.jpeg.empty() ? static_cast<const void*>("") : f.jpeg.data(),
                      f.jpeg.size(), SQLITE_STATIC);
  sqlite3_bind_int64(st, 7, h.value());
  const int rc = sqlite3_step(st);
  if (rc != SQLITE_DONE) fail(rc, "cannot write to session file");
  counts_dirty_ = true;
}

std::optional<FrameRow> SessionStore::frame_at_or_before(const StepKey& key) const {
  if (!has_frames()) return std::nullopt;
  Stmt st(
      prepare("SELECT step, camera_frame, width, height, jpeg FROM frames WHERE episode = ? AND "
              "step <= ? ORDER BY step DESC LIMIT 1"));
  sqlite3_bind_int64(st, 1, key.episode);
  sqlite3_bind_int64(st, 2, key.step);
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) fail(rc, "cannot read session file");
  FrameRow f;
  f.episode = key.episode;
  f.step = sqlite3_column_int64(st, 0);
  f.camera_frame = sqlite3_column_int64(st, 1);
  f.width = sqlite3_column_int(st, 2);
  f.height = sqlite3_column_int(st, 3);
  f.jpeg = column_bytes(st, 4);
  return f;
}

std::int64_t SessionStore::frame_count() const {
  if (!has_frames()) return 0;
  Stmt st(prepare("SELECT count(*) FROM frames"));
  return single_integer(st);
}

std::vector<StepKey> SessionStore::frame_keys() const {
  std::vector<StepKey> out;
  if (!has_frames()) return out;
  Stmt st(prepare("SELECT episode, step FROM frames ORDER BY episode, step"));
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(st, 0), sqlite3_column_int64(st, 1)});
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return out;
}

std::vector<StepRow> SessionStore::steps(std::int64_t episode) const {
  std::vector<StepRow> out;
  for_each_step(episode, [&](const StepRow& r) { out.push_back(r); });
  return out;
}

std::optional<PolicySnapshot> SessionStore::latest_policy() const {
  Stmt st(prepare(
      "SELECT id, episodes, policy_version, unix_s, bytes FROM policies ORDER BY id DESC LIMIT 1"));
  int rc = sqlite3_step(st);
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) fail(rc, "cannot read session file");
  PolicySnapshot p;
  p.id = sqlite3_column_int64(st, 0);
  p.episodes = sqlite3_column_int64(st, 1);
  p.policy_version = sqlite3_column_int64(st, 2);
  p.unix_s = sqlite3_column_double(st, 3);
  p.bytes = column_bytes(st, 4);
  return p;
}

std::int64_t SessionStore::policy_count() const {
  Stmt st(prepare("SELECT count(*) FROM policies"));
  return single_integer(st);
}

std::string SessionStore::integrity_check(bool quick) const {
  Stmt st(prepare(quick ? "PRAGMA quick_check(5)" : "PRAGMA integrity_check(5)"));
  std::string out;
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    if (!out.empty()) out += "; ";
    out += column_text(st, 0);
  }
  if ((rc & 0xff) == SQLITE_CORRUPT || (rc & 0xff) == SQLITE_NOTADB)
    return std::string("the database structure is damaged: ") + sqlite3_errmsg(db_);
  if (rc != SQLITE_DONE) fail(rc, "cannot read session file");
  return out;
}

namespace {

// The problems verify() reports: the first ten found.
class Problems {
 public:
  void add(const std::string& p) {
    if (list_.size() < 10) list_.push_back(p);
  }
  bool empty() const { return list_.empty(); }
  const std::string& front() const { return list_.front(); }
  /// "ok", or the problems joined by "; ".
  std::string text() const {
    if (list_.empty()) return "ok";
    std::string out;
    for (const std::string& p : list_) out += (out.empty() ? "" : "; ") + p;
    return out;
  }

 private:
  std::vector<std::string> list_;
};

// A row of a checked query: the statement, the checksum of its columns and the stored one.
using RowCheck = std::function<void(sqlite3_stmt*, std::uint32_t, std::uint32_t)>;
// Runs `sql` and calls `row` for each row, hashing its first `columns` columns.
using CheckedQuery = std::function<void(const std::string& sql, int columns, const RowCheck& row)>;
// The single number a count query returns (none when it returns no row).
using CountQuery = std::function<std::optional<std::int64_t>(const std::string& sql)>;

// SQLite's structure, and the header's format against the one the meta table recorded (which has
// a checksum): a changed header would otherwise read a format-3 file as format 2 or 1, without
// its frames' (or any) checksums.
void check_structure(const SessionStore& store, Problems& problems) {
  const std::string structure = store.integrity_check(false);
  if (structure != "ok") problems.add("integrity_check: " + structure);
  const int version = store.schema_version();
  const std::string recorded_version = store.meta("schema_version");
  if (recorded_version != std::to_string(version))
    problems.add("the file's header says session format " + std::to_string(version) +
                 ", its meta table " + (recorded_version.empty() ? "none" : recorded_version) +
                 " (the header was changed)");
}

// Each table's row count against the count the meta table recorded.
void check_row_counts(const SessionStore& store, bool has_frames, const CountQuery& count,
                      Problems& problems) {
  for (const char* table : {"episodes", "policies", "frames"}) {
    if (std::string_view(table) == "frames" && !has_frames) continue;
    const std::string stored = store.meta(std::string(table) + "_rows");
    const std::optional<std::int64_t> rows = count(std::string("SELECT count(*) FROM ") + table);
    if (!rows) continue;
    const std::string n = std::to_string(*rows);
    if (n != stored)
      problems.add(std::string(table) + ": " + n + " rows, the file recorded " +
                   (stored.empty() ? std::string("none") : stored) +
                   " (rows were deleted or added)");
  }
}

// An episode's row: its number, and the step count and chain of step checksums it recorded.
struct RecordedEpisode {
  std::int64_t episode;
  std::int64_t steps;
  std::uint32_t chain;
};

// Every episode row's checksum; returns the episodes with what they recorded of their steps.
std::vector<RecordedEpisode> check_episodes(const CheckedQuery& checked, Problems& problems) {
  std::vector<RecordedEpisode> episodes;
  checked(std::string("SELECT ") + kEpisodeChecked + ", crc FROM episodes ORDER BY episode",
          kEpisodeCheckedCount, [&](sqlite3_stmt* st, auto got, auto want) {
            const std::int64_t e = sqlite3_column_int64(st, 0);
            if (got != want) problems.add("episode " + std::to_string(e) + " fails its checksum");
            episodes.push_back({e, sqlite3_column_int64(st, 15),
                                static_cast<std::uint32_t>(sqlite3_column_int64(st, 16))});
          });
  return episodes;
}

// An episode's steps: each one's checksum, then their count and chain against the episode's.
void check_steps(const CheckedQuery& checked, const RecordedEpisode& want, Problems& problems) {
  const std::int64_t e = want.episode;
  std::int64_t count = 0;
  std::uint32_t chain = 0;
  checked(std::string("SELECT ") + kStepColumns +
              ", crc FROM steps WHERE episode = " + std::to_string(e) + " ORDER BY step",
          kStepColumnCount, [&](sqlite3_stmt* st, auto got, auto stored) {
            if (got != stored)
              problems.add("step " + std::to_string(sqlite3_column_int64(st, 1)) + " of episode " +
                           std::to_string(e) + " fails its checksum");
            chain = crc32(&chain, sizeof chain, stored);
            ++count;
          });
  if (count != want.steps)
    problems.add("episode " + std::to_string(e) + " holds " + std::to_string(count) +
                 " steps, it recorded " + std::to_string(want.steps) +
                 " (steps were deleted or added)");
  else if (chain != want.chain)
    problems.add("episode " + std::to_string(e) +
                 ": its steps' chain of checksums differs (steps were replaced or reordered)");
}

// Each meta row's checksum.
void check_meta_rows(const CheckedQuery& checked, Problems& problems) {
  checked("SELECT key, value, crc FROM meta", 2, [&](sqlite3_stmt* st, auto got, auto want) {
    if (got != want) problems.add("meta '" + column_text(st, 0) + "' fails its checksum");
  });
}

// Each policy snapshot's checksum.
void check_policies(const CheckedQuery& checked, Problems& problems) {
  checked("SELECT id, episodes, policy_version, unix_s, bytes, crc FROM policies", 5,
          [&](sqlite3_stmt* st, auto got, auto want) {
            if (got != want)
              problems.add("policy snapshot " + std::to_string(sqlite3_column_int64(st, 0)) +
                           " fails its checksum");
          });
}

// Each camera frame's checksum (format 3).
void check_frames(const CheckedQuery& checked, Problems& problems) {
  checked("SELECT episode, step, camera_frame, width, height, jpeg, crc FROM frames", 6,
          [&](sqlite3_stmt* st, auto got, auto want) {
            if (got != want)
              problems.add("the frame of step " + std::to_string(sqlite3_column_int64(st, 1)) +
                           " of episode " + std::to_string(sqlite3_column_int64(st, 0)) +
                           " fails its checksum");
          });
}

}  // namespace

std::string SessionStore::verify() const {
  Problems problems;
  check_structure(*this, problems);
  if (version_ < 2) {
    std::string out = problems.empty() ? std::string("ok") : problems.front();
    return out + " (session format " + std::to_string(version_) +
           " has no checksums: only SQLite's structure was checked)";
  }
  const CheckedQuery checked = [&](const std::string& sql, int columns, const RowCheck& row) {
    Stmt st(prepare(sql.c_str()));
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      RowHash h;
      for (int i = 0; i < columns; ++i) h.column(st, i);
      // A CRC-32 is stored as an integer in [0, 2^32): anything else (a flipped high byte, another
      // storage type) is damage, not a value to truncate into range.
      const std::int64_t raw = sqlite3_column_int64(st, columns);
      const bool in_range = sqlite3_column_type(st, columns) == SQLITE_INTEGER && raw >= 0 &&
                            raw <= std::int64_t{0xFFFFFFFF};
      const auto stored = in_range ? static_cast<std::uint32_t>(raw) : ~h.value();
      row(st, h.value(), stored);
    }
    if ((rc & 0xff) == SQLITE_CORRUPT || (rc & 0xff) == SQLITE_NOTADB)
      problems.add(std::string("the database structure is damaged: ") + sqlite3_errmsg(db_));
    else if (rc != SQLITE_DONE)
      fail(rc, "cannot read session file");
  };
  const CountQuery count = [&](const std::string& sql) -> std::optional<std::int64_t> {
    Stmt st(prepare(sql.c_str()));
    if (sqlite3_step(st) != SQLITE_ROW) return std::nullopt;
    return sqlite3_column_int64(st, 0);
  };
  check_meta_rows(checked, problems);
  check_row_counts(*this, has_frames(), count, problems);
  for (const RecordedEpisode& episode : check_episodes(checked, problems))
    check_steps(checked, episode, problems);
  const std::optional<std::int64_t> orphans =
      count("SELECT count(*) FROM steps WHERE episode NOT IN (SELECT episode FROM episodes)");
  if (orphans && *orphans > 0)
    problems.add(std::to_string(*orphans) + " steps belong to no episode");
  check_policies(checked, problems);
  if (has_frames()) check_frames(checked, problems);
  return problems.text();
}

}  // namespace cubedagger::record
