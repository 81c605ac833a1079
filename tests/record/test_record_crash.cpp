// A recording process is killed (SIGKILL) at random moments, many times, on one session file.
// After every kill: the file opens cleanly and passes integrity_check, every episode that had
// ended is intact, the unfinished one is an unbroken prefix of what was recorded, and whatever is
// missing was pushed less than a second before the kill. The next run reopens the file and goes
// on, which is itself checked by every following round.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <thread>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_store.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 10, kA = 6, kS = 64;
constexpr int kStepsPerEpisode = 60;
constexpr int kMaxEpisodes = 4096;
constexpr int kKills = 30;
constexpr double kMaxLoss_s = 1.0;

// Written by the recording child, read by the parent after the kill.
struct Shared {
  std::atomic<std::int64_t> pushed_ns[kMaxEpisodes * kStepsPerEpisode];  // steady clock
  std::atomic<int> ended[kMaxEpisodes];  // 1 once end_episode + flush returned
  std::atomic<int> child_failed;
  char message[1024];
};

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// False while the file holds no committed schema: missing, zero bytes, or (a kill between
// SQLite's switch to WAL, which writes the file header, and the schema's first commit) a header
// without the session tables, which the store reports as an empty session.
bool has_first_commit(const std::string& path) {
  if (!std::filesystem::exists(path) || std::filesystem::file_size(path) == 0) return false;
  try {
    SessionStore probe(path, OpenMode::kReadOnly);
    return true;
  } catch (const SessionError& e) {
    if (e.kind() == SessionErrorKind::kNotASession &&
        std::string(e.what()).find("before its first commit") != std::string::npos)
      return false;
    throw;
  }
}

[[noreturn]] void record_forever(const std::string& path, Shared* shared) {
  try {
    RecorderConfig c = test::recorder_config(kK, kA, kS);
    c.capacity = 4096;
    c.batch_period_s = 0.1;
    Recorder rec(path, c);
    StepRecord r;
    r.resize(kK, kA, kS);
    for (std::int64_t e = rec.first_free_episode(); e < kMaxEpisodes; ++e) {
      EpisodeInfo info;
      info.episode = e;
      info.task = "crash-test";
      info.method = "C3";
      rec.begin_episode(info);
      for (int s = 0; s < kStepsPerEpisode; ++s) {
        test::fill_known_step(r, e, s);
        if (!rec.push(r, test::known_reward(e, s))) {
          std::snprintf(shared->message, sizeof shared->message, "push dropped: %s",
                        rec.status().message.c_str());
          shared->child_failed = 1;
          ::_exit(4);
        }
        shared->pushed_ns[e * kStepsPerEpisode + s] = steady_ns();
        std::this_thread::sleep_for(std::chrono::microseconds(700));
      }
      rec.end_episode(e, "success", double(e));
      if (rec.flush(5.0)) shared->ended[e] = 1;
    }
  } catch (const std::exception& ex) {
    std::snprintf(shared->message, sizeof shared->message, "%s", ex.what());
    shared->child_failed = 1;
    ::_exit(3);
  }
  while (true) ::pause();
}

// One round: a recording child on `path`, SIGKILLed after `delay_us`, then reaped. `kill_ns` is
// the moment of the kill (steady clock), `wstatus` the child's wait status.
void record_then_kill(const std::string& path, Shared* shared, int delay_us, int round,
                      std::int64_t* kill_ns, int* wstatus) {
  fflush(nullptr);
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) record_forever(path, shared);
  std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  *kill_ns = steady_ns();
  ASSERT_EQ(::waitpid(pid, wstatus, 0), pid);
  ASSERT_FALSE(shared->child_failed.load())
      << "round " << round << ": the recorder failed: " << shared->message;
}

TEST(RecordCrash, SigkillAtRandomMomentsLosesAtMostTheLastSecond) {
  TempDir dir;
  const std::string path = dir.file("crash.cdsession");
  void* mem =
      ::mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(mem, MAP_FAILED);
  auto* shared = new (mem) Shared();

  std::mt19937 rng(20261213);
  double max_loss_s = 0;
  std::int64_t total_lost = 0;
  for (int kill = 0; kill < kKills; ++kill) {
    // Every fifth kill lands within the first milliseconds (opening, schema creation, reopening
    // after the previous crash); the others anywhere in the next 1.2 s of recording.
    const int delay_us = kill % 5 == 0 ? int(rng() % 30000) : 100000 + int(rng() % 1100000);
    std::int64_t kill_ns = 0;
    int wstatus = 0;
    ASSERT_NO_FATAL_FAILURE(record_then_kill(path, shared, delay_us, kill, &kill_ns, &wstatus));
    ASSERT_TRUE(WIFSIGNALED(wstatus)) << "round " << kill << ": the child exited by itself";

    if (!has_first_commit(path)) {
      // Killed before the first commit: nothing may have been recorded yet.
      ASSERT_EQ(shared->pushed_ns[0].load(), 0) << "round " << kill;
      continue;
    }
    SessionStore store(path, OpenMode::kReadOnly);
    ASSERT_EQ(store.integrity_check(), "ok") << "round " << kill;
    std::vector<char> stored(std::size_t(kMaxEpisodes) * kStepsPerEpisode, 0);
    for (const EpisodeInfo& info : store.episodes()) {
      ASSERT_LT(info.episode, kMaxEpisodes);
      std::int64_t n = 0;
      store.for_each_step(info.episode, [&](const StepRow& row) {
        // An unbroken prefix, each step exactly as recorded.
        ASSERT_EQ(row.record.step, n) << "round " << kill << ": gap in episode " << info.episode;
        ASSERT_TRUE(test::matches_known(row.record, row.reward, info.episode, n))
            << "round " << kill;
        stored[std::size_t(info.episode * kStepsPerEpisode + n)] = 1;
        ++n;
      });
      if (shared->ended[info.episode].load()) {
        EXPECT_EQ(n, kStepsPerEpisode)
            << "round " << kill << ": ended episode " << info.episode << " lost steps";
        EXPECT_TRUE(info.ended) << "round " << kill << ": episode " << info.episode;
        EXPECT_EQ(info.outcome, "success") << "round " << kill;
        EXPECT_EQ(info.score, double(info.episode));
      }
    }
    for (int e = 0; e < kMaxEpisodes; ++e) {
      if (shared->ended[e].load() && !stored[std::size_t(e * kStepsPerEpisode)])
        ADD_FAILURE() << "round " << kill << ": ended episode " << e << " is missing";
      for (int s = 0; s < kStepsPerEpisode; ++s) {
        const std::size_t g = std::size_t(e * kStepsPerEpisode + s);
        const std::int64_t pushed = shared->pushed_ns[g].load();
        if (pushed == 0 || stored[g]) continue;
        const double loss_s = double(kill_ns - pushed) * 1e-9;
        max_loss_s = std::max(max_loss_s, loss_s);
        ++total_lost;
        EXPECT_LE(loss_s, kMaxLoss_s) << "round " << kill << ": episode " << e << " step " << s
                                      << " was pushed " << loss_s << " s before the kill and lost";
        shared->pushed_ns[g] = 0;  // counted once; a later run never rewrites it
      }
    }
  }
  SessionStore store(path, OpenMode::kReadOnly);
  std::printf(
      "%d kills: %lld steps in the file, %lld lost in all, oldest lost step pushed %.3f s "
      "before its kill\n",
      kKills, static_cast<long long>(store.total_steps()), static_cast<long long>(total_lost),
      max_loss_s);
  EXPECT_GT(store.total_steps(), 1000);
  ::munmap(mem, sizeof(Shared));
}

// The first milliseconds of a new file (creation, the switch to WAL, the schema's commit), many
// times: whatever moment the kill lands on, the file left behind reads as empty or as what was
// committed, and a new recording into it starts.
TEST(RecordCrash, SigkillWhileANewFileIsCreatedLeavesAFileThatOpens) {
  TempDir dir;
  const std::string path = dir.file("new.cdsession");
  void* mem =
      ::mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(mem, MAP_FAILED);
  std::mt19937 rng(20261223);
  int empty = 0, committed = 0;
  for (int kill = 0; kill < 80; ++kill) {
    for (const char* extra : {"", "-wal", "-shm", "-journal", ".lock"})
      std::filesystem::remove(path + extra);
    auto* shared = new (mem) Shared();
    std::int64_t kill_ns = 0;
    int wstatus = 0;
    ASSERT_NO_FATAL_FAILURE(
        record_then_kill(path, shared, int(rng() % 6000), kill, &kill_ns, &wstatus));
    if (!has_first_commit(path)) {
      ++empty;
    } else {
      ++committed;
      SessionStore store(path, OpenMode::kReadOnly);
      ASSERT_EQ(store.integrity_check(), "ok") << "round " << kill;
    }
    RecorderConfig c = test::recorder_config(kK, kA, kS);
    Recorder rec(path, c);
    ASSERT_TRUE(rec.close()) << "round " << kill << ": " << rec.status().message;
  }
  std::printf("80 kills of a new recording: %d left an empty file, %d a committed schema\n", empty,
              committed);
  ::munmap(mem, sizeof(Shared));
}

}  // namespace
}  // namespace cubedagger::record
