// The programs on a failing disk, run as a user runs them: `cubedagger run --record`, its run
// folder, `cubedagger export` and the offscreen studio on a full filesystem (a small tmpfs), a
// read-only one (a read-only bind mount) and a disk that answers EIO (an LD_PRELOAD shim,
// eio_shim.c), all inside a private mount namespace of this test. Each must end within a bound,
// with a message naming the file and the fix and a nonzero exit code; Ctrl-C must end a run at
// once.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cubedagger/record/session_store.hpp"
#include "mount_test_util.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

using test::Mount;

struct Outcome {
  int code = -1;               ///< exit code, or -signal
  std::string output;          ///< stdout and stderr
  double seconds = 0;          ///< from start to exit
  double after_signal_s = -1;  ///< from the signal to exit, when one was sent
};

struct Launch {
  Launch(std::vector<std::string> a) : argv(std::move(a)) {}  // NOLINT: implicit on purpose
  std::vector<std::string> argv;
  std::vector<std::string> env;  ///< NAME=VALUE added to the environment
  double signal_after_s = -1;    ///< send SIGINT this long after the start
  bool ignore_sigint = false;    ///< start it with SIGINT ignored, as a shell's background job
  double timeout_s = 60;         ///< SIGKILL after this (the test then fails on the time)
  /// With signal_after_s: not before this file exists. The run makes its session file after it
  /// installs its SIGINT handler, so a slow start on a loaded machine is not killed first.
  std::string signal_when_exists;
};

Outcome run(const Launch& l, const std::string& log) {
  const auto t0 = std::chrono::steady_clock::now();
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    for (const std::string& e : l.env) ::putenv(const_cast<char*>(e.c_str()));
    if (l.ignore_sigint) ::signal(SIGINT, SIG_IGN);
    std::vector<char*> args;
    for (const std::string& a : l.argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  Outcome o;
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  bool signalled = false;
  double signal_at = 0;
  int status = 0;
  while (true) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (!signalled && l.signal_after_s >= 0 && elapsed() >= l.signal_after_s &&
        (l.signal_when_exists.empty() || fs::exists(l.signal_when_exists))) {
      ::kill(pid, SIGINT);
      signalled = true;
      signal_at = elapsed();
    }
    if (elapsed() > l.timeout_s) ::kill(pid, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  o.seconds = elapsed();
  if (signalled) o.after_signal_s = o.seconds - signal_at;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  o.output = test::read_bytes(log);
  return o;
}

std::string cli() {
  const char* exe = std::getenv("CUBEDAGGER_CLI");
  return exe ? exe : "";
}

std::vector<std::string> run_args(const std::string& out, const std::string& record,
                                  int episodes = 20) {
  std::vector<std::string> a = {cli(),
                                "run",
                                "--task",
                                "pendulum",
                                "--method",
                                "C3",
                                "--episodes",
                                std::to_string(episodes),
                                "--eval-episodes",
                                "1",
                                "--quiet",
                                "--out",
                                out};
  if (!record.empty()) {
    a.push_back("--record");
    a.push_back(record);
  }
  return a;
}

void fill(const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  std::vector<char> block(64 * 1024, 'x');
  while (f.write(block.data(), std::streamsize(block.size()))) {
  }
}

bool has(const Outcome& o, const std::string& text) {
  return o.output.find(text) != std::string::npos;
}

#define EXPECT_SAYS(o, text) \
  EXPECT_TRUE(has(o, text)) << "missing '" << text << "' in:\n" << o.output

// `path`, made a new folder.
std::string new_folder(const std::string& path) {
  fs::create_directory(path);
  return path;
}

// A small filesystem (a tmpfs of `size`, e.g. "1m") at DIR/disk, for the test's scope: a disk
// that fills up.
struct SmallDisk {
  SmallDisk(const TempDir& dir, const std::string& size)
      : path(new_folder(dir.file("disk"))), mount(path, "tmpfs", ("size=" + size).c_str()) {}
  const std::string path;
  Mount mount;
};

// A read-only folder at DIR/ro (a read-only bind mount), for the test's scope.
struct ReadOnlyFolder {
  explicit ReadOnlyFolder(const TempDir& dir) : path(new_folder(dir.file("ro"))), mount(path) {}
  const std::string path;
  Mount mount;
};

TEST(CliFaults, RunRecordingToAFullDiskStopsWithinSecondsAndSaysWhy) {
  REQUIRE_MOUNTS();
  ASSERT_FALSE(cli().empty());
  TempDir dir;
  const SmallDisk disk(dir, "1m");
  const std::string session = disk.path + "/s.cdsession";
  const Outcome o = run({run_args(dir.file("out"), session)}, dir.file("log"));
  std::printf("full disk: exit %d after %.2f s\n", o.code, o.seconds);
  EXPECT_EQ(o.code, 1) << o.output;
  EXPECT_LT(o.seconds, 15.0) << o.output;
  EXPECT_SAYS(o, "RECORDING STOPPED");
  EXPECT_SAYS(o, "disk is full");
  EXPECT_SAYS(o, session);
  EXPECT_SAYS(o, "Free some space");
  EXPECT_SAYS(o, "--resume " + session);
  EXPECT_FALSE(fs::exists(dir.file("out")));
  // What was committed reads back.
  SessionStore store(session, OpenMode::kReadOnly);
  EXPECT_GT(store.total_steps(), 0);
  EXPECT_EQ(store.integrity_check(true), "ok");
}

TEST(CliFaults, RunRecordingIntoAReadOnlyFolderFailsAtOnce) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const ReadOnlyFolder folder(dir);
  const std::string& ro = folder.path;
  const Outcome o = run({run_args(dir.file("out"), ro + "/s.cdsession")}, dir.file("log"));
  EXPECT_EQ(o.code, 1) << o.output;
  EXPECT_LT(o.seconds, 10.0);
  EXPECT_SAYS(o, "read-only");
  EXPECT_SAYS(o, ro + "/s.cdsession");
  EXPECT_SAYS(o, "writable folder");
}

TEST(CliFaults, RunFolderOnAFullOrReadOnlyDiskIsAClearError) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const SmallDisk disk(dir, "64k");
  fill(disk.path + "/filler");
  const ReadOnlyFolder ro(dir);
  for (const std::string& out : {disk.path + "/run", ro.path + "/run"}) {
    const Outcome o = run({run_args(out, "", 2)}, dir.file("log"));
    EXPECT_EQ(o.code, 1) << o.output;
    EXPECT_SAYS(o, out);
    EXPECT_TRUE(has(o, "disk is full") || has(o, "read-only")) << o.output;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(CliFaults, SigintEndsARunAtOnceAndTheSessionMarksTheEpisode) {
  REQUIRE_MOUNTS();
  TempDir dir;
  // The session on a disk of its own (a tmpfs with room for this run): the bound is on the
  // program's answer to the signal. On the machine's disk it also held that disk's latency: the
  // close after the signal commits with about five fsyncs, and a disk kept busy by the other
  // tests of a full suite may take hundreds of milliseconds for each.
  const SmallDisk disk(dir, "256m");
  const std::string session = disk.path + "/s.cdsession";
  for (bool ignored : {false, true}) {
    fs::remove(session);
    Launch l{run_args(dir.file("out"), session, 100000)};
    l.signal_after_s = 1.5;
    l.signal_when_exists = session;
    l.ignore_sigint = ignored;  // a background job of a script: Ctrl-C must still work
    const Outcome o = run(l, dir.file("log"));
    std::printf("SIGINT%s: exit %d, %.3f s after the signal\n",
                ignored ? " (inherited ignored)" : "", o.code, o.after_signal_s);
    EXPECT_EQ(o.code, 130) << o.output;
    EXPECT_LT(o.after_signal_s, 2.0) << o.output;
    EXPECT_SAYS(o, "SIGINT");
    EXPECT_SAYS(o, "--resume " + session);
    SessionStore store(session, OpenMode::kReadOnly);
    const auto episodes = store.episodes();
    ASSERT_FALSE(episodes.empty());
    EXPECT_EQ(episodes.back().outcome, "interrupted");
    EXPECT_EQ(store.integrity_check(true), "ok");
  }
}

TEST(CliFaults, SigintOnAFullDiskEndsTheRunAtOnce) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const SmallDisk disk(dir, "1m");
  Launch l{run_args(dir.file("out"), disk.path + "/s.cdsession", 100000)};
  l.signal_after_s = 1.0;
  l.signal_when_exists = disk.path + "/s.cdsession";
  const Outcome o = run(l, dir.file("log"));
  std::printf("SIGINT on a full disk: exit %d, %.3f s after the signal\n", o.code,
              o.after_signal_s);
  // Either the signal or the full disk ended it, within the bound, never a hang.
  EXPECT_TRUE(o.code == 130 || o.code == 1) << o.output;
  EXPECT_LT(o.after_signal_s, 2.0) << o.output;
}

TEST(CliFaults, AnIoErrorStopsTheRecordingAtOnce) {
  REQUIRE_MOUNTS();
  const char* shim = std::getenv("CUBEDAGGER_EIO_SHIM");
  ASSERT_TRUE(shim) << "CUBEDAGGER_EIO_SHIM is not set (tests/record/CMakeLists.txt sets it)";
  TempDir dir;
  const std::string session = dir.file("s.cdsession");
  Launch l{run_args(dir.file("out"), session)};
  l.env = {std::string("LD_PRELOAD=") + shim, "CUBEDAGGER_EIO_PATH=" + session,
           "CUBEDAGGER_EIO_AFTER=60"};
  const Outcome o = run(l, dir.file("log"));
  std::printf("EIO: exit %d after %.2f s\n", o.code, o.seconds);
  EXPECT_EQ(o.code, 1) << o.output;
  EXPECT_LT(o.seconds, 10.0) << o.output;
  EXPECT_SAYS(o, "I/O error");
  EXPECT_SAYS(o, session);
  EXPECT_SAYS(o, "another disk");
}

// A small finished session to export.
std::string recorded(const TempDir& dir) {
  const std::string session = dir.file("s.cdsession");
  const Outcome o = run({run_args(dir.file("rec"), session, 3)}, dir.file("rec.log"));
  if (o.code != 0) throw std::runtime_error(o.output);
  return session;
}

TEST(CliFaults, ExportToAFullReadOnlyOrFailingDiskIsAClearErrorNeverACrash) {
  REQUIRE_MOUNTS();
  TempDir dir;
  const std::string session = recorded(dir);
  const SmallDisk small(dir, "20k");
  const ReadOnlyFolder folder(dir);
  const std::string &disk = small.path, &ro = folder.path;
  struct Case {
    std::string out, says;
    std::vector<std::string> env;
  };
  const char* shim = std::getenv("CUBEDAGGER_EIO_SHIM");
  ASSERT_TRUE(shim);
  const std::vector<Case> cases = {
      {disk + "/out.hdf5", "disk is full", {}},
      {ro + "/out.hdf5", "read-only", {}},
      {dir.file("eio.hdf5"),
       "Input/output error",
       {std::string("LD_PRELOAD=") + shim, "CUBEDAGGER_EIO_PATH=eio.hdf5"}},
  };
  for (const Case& c : cases) {
    Launch l{{cli(), "export", session, c.out}};
    l.env = c.env;
    const Outcome o = run(l, dir.file("log"));
    EXPECT_EQ(o.code, 1) << c.out << ":\n" << o.output;  // not a signal
    EXPECT_SAYS(o, c.says);
    EXPECT_SAYS(o, c.out);
    EXPECT_FALSE(fs::exists(c.out));
    EXPECT_FALSE(fs::exists(c.out + ".partial"));
  }
}

TEST(CliFaults, StudioRecordingToAFullDiskStopsAndSaysWhy) {
  REQUIRE_MOUNTS();
  const char* studio = std::getenv("CUBEDAGGER_STUDIO_EXE");
  if (!studio || !*studio) GTEST_SKIP() << "this build has no studio";
  TempDir dir;
  const SmallDisk disk(dir, "1m");
  const std::string session = disk.path + "/s.cdsession";
  Launch l{{studio, "--offscreen", "--settings", dir.file("s.ini"), "--task", "pendulum",
            "--episodes", "12", "--evaluate-every", "0", "--rate", "0", "--steps", "200",
            "--record", session}};
  l.env = {"QT_QPA_PLATFORM=offscreen"};
  const Outcome o = run(l, dir.file("log"));
  std::printf("studio, full disk: exit %d after %.2f s\n", o.code, o.seconds);
  EXPECT_EQ(o.code, 1) << o.output;
  EXPECT_LT(o.seconds, 40.0) << o.output;
  // Stopped, or still failing when the last flush gave up: either way said, with exit code 1.
  EXPECT_SAYS(o, "disk is full");
  EXPECT_SAYS(o, session);
  EXPECT_SAYS(o, "Free some space");
}

}  // namespace
}  // namespace cubedagger::record
