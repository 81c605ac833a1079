// Faults of the disk under a recording, made real: a full filesystem (a small tmpfs) and a
// read-only folder (a read-only bind mount; chmod does not stop root). Both live in a private
// mount namespace of this test process, so nothing outside it sees them.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sqlite3.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/robomimic.hpp"
#include "cubedagger/record/session_store.hpp"
#include "mount_test_util.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 10, kA = 6, kS = 902;  // the real robot's sizes: about 6 KB per step

using test::Mount;

RecorderConfig robot_config() {
  RecorderConfig c = test::recorder_config(kK, kA, kS);
  c.capacity = 1024;
  c.batch_period_s = 0.05;
  c.retry_period_s = 0.05;
  return c;
}

// Begins episode 0 of the scooping task and sizes `r` for the real robot's steps.
void begin_scoop_episode(Recorder& rec, StepRecord& r) {
  EpisodeInfo info;
  info.episode = 0;
  info.task = "scoop";
  rec.begin_episode(info);
  r.resize(kK, kA, kS);
}

// Fill the filesystem of `path` until `leave_bytes` remain (roughly).
void write_filler(const std::string& path, std::size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  std::vector<char> block(64 * 1024, 'x');
  for (std::size_t done = 0; done < bytes && out; done += block.size())
    out.write(block.data(), std::streamsize(std::min(block.size(), bytes - done)));
}

template <typename Pred>
bool wait_until(Pred pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

TEST(RecordFaults, FullDiskKeepsCommittedStepsQueuesTheRestAndRecoversWhenSpaceReturns) {
  REQUIRE_MOUNTS();
  TempDir dir;
  Mount tmpfs(dir.path(), "tmpfs", "size=3m");
  const std::string path = dir.file("s.cdsession");
  const std::string filler = dir.file("filler.bin");
  write_filler(filler, 2 * 1024 * 1024);  // about 1 MB stays free: ~150 steps

  Recorder rec(path, robot_config());
  StepRecord r;
  begin_scoop_episode(rec, r);
  const int kSteps = 400;
  for (int s = 0; s < kSteps; ++s) {
    test::fill_known_step(r, 0, s);
    ASSERT_TRUE(rec.push(r, test::known_reward(0, s)));
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ASSERT_TRUE(wait_until([&] { return rec.status().failures > 0; }, 10.0))
      << "the disk never filled up";
  RecorderStatus st = rec.status();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("disk is full"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find(path), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("Free some space"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("waiting"), std::string::npos) << st.message;
  EXPECT_LT(st.written, std::uint64_t(kSteps));
  EXPECT_EQ(st.dropped, 0u);
  const std::uint64_t committed = st.written;
  {
    // What was committed before the disk filled reads back intact, while the recorder retries.
    SessionStore reader(path, OpenMode::kReadOnly);
    EXPECT_EQ(reader.step_count(0), std::int64_t(committed));
    std::int64_t n = 0;
    reader.for_each_step(0, [&](const StepRow& row) {
      EXPECT_TRUE(test::matches_known(row.record, row.reward, 0, n++));
    });
  }
  // Space comes back: the queued steps go to disk, nothing is lost.
  std::filesystem::remove(filler);
  EXPECT_TRUE(rec.flush(10.0));
  st = rec.status();
  EXPECT_TRUE(st.ok) << st.message;
  EXPECT_EQ(st.written, std::uint64_t(kSteps));
  EXPECT_EQ(st.dropped, 0u);
  EXPECT_TRUE(rec.close());
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.integrity_check(), "ok");
  std::int64_t n = 0;
  reader.for_each_step(0, [&](const StepRow& row) {
    EXPECT_TRUE(test::matches_known(row.record, row.reward, 0, n++));
  });
  EXPECT_EQ(n, kSteps);
}

TEST(RecordFaults, ADiskThatStaysFullStopsTheRecordingWithinTheBound) {
  REQUIRE_MOUNTS();
  TempDir dir;
  Mount tmpfs(dir.path(), "tmpfs", "size=3m");
  const std::string path = dir.file("s.cdsession");
  write_filler(dir.file("filler.bin"), 2 * 1024 * 1024);
  RecorderConfig c = robot_config();
  c.give_up_after_s = 1.0;
  Recorder rec(path, c);
  EpisodeInfo info;
  info.task = "scoop";
  rec.begin_episode(info);
  StepRecord r;
  r.resize(kK, kA, kS);
  int s = 0;
  for (; s < 400; ++s) {
    test::fill_known_step(r, 0, s);
    rec.push(r, test::known_reward(0, s));
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ASSERT_TRUE(wait_until([&] { return rec.status().failures > 0; }, 10.0));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(wait_until([&] { return rec.status().stopped; }, 10.0));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("full disk: the recording stopped %.2f s after the first failure (bound 1 s)\n",
              waited);
  EXPECT_LT(waited, 2.5);
  RecorderStatus st = rec.status();
  EXPECT_FALSE(st.ok);
  EXPECT_EQ(st.stop_kind, SessionErrorKind::kDiskFull);
  EXPECT_NE(st.message.find("RECORDING STOPPED"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find(path), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("Free some space"), std::string::npos) << st.message;
  EXPECT_GT(st.lost_at_stop, 0u);
  EXPECT_EQ(st.pending(), 0u);
  // Later steps are refused and counted, never silently dropped.
  test::fill_known_step(r, 0, s);
  EXPECT_FALSE(rec.push(r));
  EXPECT_EQ(rec.status().not_recorded, 1u);
  EXPECT_FALSE(rec.flush(0.1));
  EXPECT_FALSE(rec.close(0.1));
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.step_count(0), std::int64_t(st.written));
}

TEST(RecordFaults, AnIoErrorStopsTheRecordingAtOnce) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  RecorderConfig c = robot_config();
  std::atomic<int> commits{0};
  // The disk fails from the fourth transaction on, as a dying one does (EIO).
  c.before_commit = [&] {
    if (++commits > 3)
      throw make_session_error(SQLITE_IOERR_WRITE | (EIO << 16), path,
                               "cannot write to session file", "disk I/O error");
  };
  Recorder rec(path, c);
  StepRecord r;
  r.resize(kK, kA, kS);
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < 200 && !rec.status().stopped; ++s) {
    test::fill_known_step(r, 0, s);
    rec.push(r, test::known_reward(0, s));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(wait_until([&] { return rec.status().stopped; }, 5.0));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const RecorderStatus st = rec.status();
  EXPECT_EQ(st.stop_kind, SessionErrorKind::kIo);
  EXPECT_EQ(st.failures, 1u) << "an I/O error is not retried";
  EXPECT_NE(st.message.find("I/O error"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("another disk"), std::string::npos) << st.message;
  EXPECT_LT(waited, 2.0);
  rec.close(0.1);
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.step_count(0), std::int64_t(st.written));
  EXPECT_EQ(reader.integrity_check(), "ok");
}

TEST(RecordFaults, FullDiskAtCreationIsAClearError) {
  REQUIRE_MOUNTS();
  TempDir dir;
  Mount tmpfs(dir.path(), "tmpfs", "size=1m");
  write_filler(dir.file("filler.bin"), 4 * 1024 * 1024);  // stops at ENOSPC
  try {
    Recorder rec(dir.file("s.cdsession"), robot_config());
    FAIL() << "a session was created on a full disk";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kDiskFull) << e.what();
    EXPECT_NE(std::string(e.what()).find("disk is full"), std::string::npos) << e.what();
  }
}

// A finished session in `dir`, then the folder becomes read-only.
std::string recorded_session(const std::string& dir, int steps) {
  const std::string path = dir + "/s.cdsession";
  Recorder rec(path, robot_config());
  StepRecord r;
  begin_scoop_episode(rec, r);
  for (int s = 0; s < steps; ++s) {
    test::fill_known_step(r, 0, s);
    rec.push(r, test::known_reward(0, s));
  }
  rec.end_episode(0, "success", 1.0);
  if (!rec.close()) throw std::runtime_error("recording failed: " + rec.status().message);
  return path;
}

// A process dies in the middle of a write in rollback-journal mode (the recorder does this only
// while it switches a new file to WAL; here a bulk delete with a one-page cache, so that SQLite
// has already written uncommitted pages into the file): a hot "-journal" is left beside it.
void die_inside_a_write(const std::string& path) {
  fflush(nullptr);
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    sqlite3* db = nullptr;
    if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) ::_exit(3);
    if (sqlite3_exec(db,
                     "PRAGMA journal_mode=DELETE; PRAGMA cache_size=1; BEGIN; DELETE FROM steps;",
                     nullptr, nullptr, nullptr) != SQLITE_OK)
      ::_exit(4);
    ::kill(::getpid(), SIGKILL);
    ::_exit(5);
  }
  int wstatus = 0;
  ASSERT_EQ(::waitpid(pid, &wstatus, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(wstatus)) << "child status " << wstatus;
  ASSERT_TRUE(std::filesystem::exists(path + "-journal"));
}

TEST(RecordFaults, AWriteInterruptedInRollbackModeIsUndoneBeforeReadingOrRecording) {
  TempDir dir;
  const std::string path = recorded_session(dir.path(), 30);
  const std::string before = test::read_bytes(path);
  die_inside_a_write(path);
  ASSERT_NE(test::read_bytes(path), before) << "the interrupted write did not reach the file";
  {
    SessionStore reader(path, OpenMode::kReadOnly);
    EXPECT_EQ(reader.step_count(0), 30);
    EXPECT_EQ(reader.integrity_check(), "ok");
  }
  EXPECT_FALSE(std::filesystem::exists(path + "-journal"));
  EXPECT_EQ(test::read_bytes(path), before);

  // The recorder reopens such a file too, and goes on after what was committed.
  die_inside_a_write(path);
  {
    Recorder rec(path, robot_config());
    EXPECT_EQ(rec.first_free_episode(), 1);
    ASSERT_TRUE(rec.close()) << rec.status().message;
  }
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.step_count(0), 30);
}

TEST(RecordFaults, AnInterruptedWriteOnAReadOnlyFolderSaysWhatToDo) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const std::string path = recorded_session(dir.path(), 30);
  die_inside_a_write(path);
  const std::string interrupted = test::read_bytes(path);
  Mount ro(dir.path());
  try {
    SessionStore reader(path, OpenMode::kReadOnly);
    FAIL() << "a file with an unfinished write was read without undoing it";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kReadOnly) << e.what();
    EXPECT_NE(std::string(e.what()).find("-journal"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("interrupted recording"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("writable folder"), std::string::npos) << e.what();
  }
  EXPECT_EQ(test::read_bytes(path), interrupted);
  EXPECT_TRUE(std::filesystem::exists(path + "-journal"));
}

TEST(RecordFaults, ReadOnlyFolderRefusesRecordingButStillReads) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const std::string path = recorded_session(dir.path(), 30);
  const std::string before = test::read_bytes(path);
  Mount ro(dir.path());
  // The mount really stops root (chmod would not).
  int fd = ::open(dir.file("probe").c_str(), O_CREAT | O_WRONLY, 0644);
  ASSERT_LT(fd, 0);
  ASSERT_EQ(errno, EROFS);

  for (const std::string& target : {path, dir.file("new.cdsession")}) {
    try {
      Recorder rec(target, robot_config());
      FAIL() << "recording into a read-only folder was accepted: " << target;
    } catch (const SessionError& e) {
      EXPECT_EQ(e.kind(), SessionErrorKind::kReadOnly) << e.what();
      EXPECT_NE(std::string(e.what()).find("read-only"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(dir.path()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("writable folder"), std::string::npos) << e.what();
    }
  }
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.step_count(0), 30);
  EXPECT_TRUE(test::matches_known(reader.steps(0)[29].record, reader.steps(0)[29].reward, 0, 29));
  try {
    export_robomimic(reader, dir.file("out.hdf5"));
    FAIL() << "export into a read-only folder was accepted";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kReadOnly) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("out.hdf5.partial")));
  EXPECT_EQ(test::read_bytes(path), before);
}

// Records `steps` known steps of episode 0 into `path` in a child process that then dies by
// SIGKILL, its write-ahead log still beside the file.
void record_then_die(const std::string& path, int steps) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      Recorder rec(path, robot_config());
      StepRecord r;
      r.resize(kK, kA, kS);
      for (int s = 0; s < steps; ++s) {
        test::fill_known_step(r, 0, s);
        rec.push(r, test::known_reward(0, s));
      }
      if (!rec.flush(5.0)) ::_exit(3);
      ::kill(::getpid(), SIGKILL);
    } catch (...) {
      ::_exit(4);
    }
    ::_exit(5);
  }
  int wstatus = 0;
  ASSERT_EQ(::waitpid(pid, &wstatus, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(wstatus)) << "child status " << wstatus;
}

TEST(RecordFaults, CrashedSessionOnAFolderThatBecameReadOnlyStillReads) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  ASSERT_NO_FATAL_FAILURE(record_then_die(path, 40));
  ASSERT_TRUE(std::filesystem::exists(path + "-wal"));
  Mount ro(dir.path());
  SessionStore reader(path, OpenMode::kReadOnly);
  EXPECT_EQ(reader.step_count(0), 40);
}

TEST(RecordFaults, ACrashLogWithoutItsIndexOnAReadOnlyFolderSaysWhatToDo) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  ASSERT_NO_FATAL_FAILURE(record_then_die(path, 10));
  std::filesystem::remove(path + "-shm");  // e.g. copied without it
  ASSERT_TRUE(std::filesystem::exists(path + "-wal"));
  Mount ro(dir.path());
  try {
    SessionStore reader(path, OpenMode::kReadOnly);
    // Some SQLite builds read it anyway: then every committed step must be there.
    EXPECT_EQ(reader.step_count(0), 10);
  } catch (const SessionError& e) {
    EXPECT_EQ(e.kind(), SessionErrorKind::kReadOnly) << e.what();
    EXPECT_NE(std::string(e.what()).find("-wal"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("writable folder"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cubedagger::record
