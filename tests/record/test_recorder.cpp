// The real-time recorder: steps go from the control thread to the file in order, without
// allocating, and a full queue drops (and reports) instead of blocking.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <new>
#include <thread>

#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_store.hpp"
#include "record_test_util.hpp"

// Count the allocations made by the thread that asked for counting.
namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a) {
  if (g_counting) ++g_allocations;
  std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace cubedagger::record {
namespace {

using test::TempDir;

constexpr int kK = 4, kA = 3, kS = 16;

RecorderConfig small_config() {
  RecorderConfig c = test::recorder_config(kK, kA, kS);
  c.capacity = 256;
  c.batch_period_s = 0.05;
  return c;
}

EpisodeInfo info(std::int64_t episode) {
  EpisodeInfo e;
  e.episode = episode;
  e.task = "pendulum";
  e.method = "C3";
  e.params_json = R"({"method":{"name":"C3"}})";
  e.seed = 42;
  return e;
}

TEST(Recorder, RecordsEpisodesAndStepsInOrder) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  {
    // Room for every step: this test is about order and contents, not about a slow writer (a
    // loaded machine may not schedule it within the 30 ms the pushes take).
    RecorderConfig c = small_config();
    c.capacity = 512;
    Recorder rec(path, c);
    EXPECT_EQ(rec.first_free_episode(), 0);
    StepRecord r;
    r.resize(kK, kA, kS);
    for (int e = 0; e < 3; ++e) {
      rec.begin_episode(info(e));
      for (int s = 0; s < 100; ++s) {
        test::fill_known_step(r, e, s);
        ASSERT_TRUE(rec.push(r, test::known_reward(e, s)));
        if (s % 10 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      rec.end_episode(e, e == 1 ? "failure" : "success", 10.0 + e);
    }
    EXPECT_TRUE(rec.flush(5.0));
    const RecorderStatus st = rec.status();
    EXPECT_TRUE(st.ok) << st.message;
    EXPECT_EQ(st.pushed, 300u);
    EXPECT_EQ(st.written, 300u);
    EXPECT_EQ(st.dropped, 0u);
    EXPECT_GE(st.commits, 1u);
    EXPECT_TRUE(rec.close());
  }
  SessionStore store(path, OpenMode::kReadOnly);
  auto eps = store.episodes();
  ASSERT_EQ(eps.size(), 3u);
  for (int e = 0; e < 3; ++e) {
    EXPECT_TRUE(eps[e].ended);
    EXPECT_EQ(eps[e].outcome, e == 1 ? "failure" : "success");
    EXPECT_EQ(eps[e].score, 10.0 + e);
    EXPECT_EQ(eps[e].heads, kK);
    EXPECT_EQ(eps[e].state_dim, kS);
    EXPECT_GT(eps[e].end_unix_s, eps[e].start_unix_s);
    std::int64_t n = 0;
    store.for_each_step(e, [&](const StepRow& row) {
      EXPECT_TRUE(test::matches_known(row.record, row.reward, e, n));
      EXPECT_EQ(row.in_dataset, row.record.has_expert);
      ++n;
    });
    EXPECT_EQ(n, 100);
  }
}

TEST(Recorder, PushNeverAllocates) {
  TempDir dir;
  RecorderConfig c = small_config();
  c.capacity = 4096;
  Recorder rec(dir.file("s.cdsession"), c);
  rec.begin_episode(info(0));
  StepRecord r;
  r.resize(kK, kA, kS);
  long allocations = 0;
  for (int s = 0; s < 2000; ++s) {
    test::fill_known_step(r, 0, s);
    g_allocations = 0;
    g_counting = true;
    rec.push(r, 0.0);
    g_counting = false;
    allocations += g_allocations;
    if (s % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(rec.status().dropped, 0u);
  EXPECT_TRUE(rec.close());
}

TEST(Recorder, FullQueueDropsLoudlyInsteadOfBlocking) {
  TempDir dir;
  RecorderConfig c = small_config();
  c.capacity = 8;
  c.batch_period_s = 30.0;  // the writer sleeps: nothing leaves the queue until flush()
  Recorder rec(dir.file("s.cdsession"), c);
  StepRecord r;
  r.resize(kK, kA, kS);
  int accepted = 0;
  for (int s = 0; s < 20; ++s) {
    test::fill_known_step(r, 0, s);
    accepted += rec.push(r) ? 1 : 0;
  }
  EXPECT_EQ(accepted, 8);
  RecorderStatus st = rec.status();
  EXPECT_FALSE(st.ok);
  EXPECT_EQ(st.dropped, 12u);
  EXPECT_NE(st.message.find("12 steps were DROPPED"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("s.cdsession"), std::string::npos) << st.message;
  EXPECT_TRUE(rec.flush(5.0));
  EXPECT_EQ(rec.status().written, 8u);
  rec.close();
  SessionStore store(dir.file("s.cdsession"), OpenMode::kReadOnly);
  EXPECT_EQ(store.step_count(0), 8);
}

TEST(Recorder, StepOfOtherSizesIsRejectedAndReported) {
  TempDir dir;
  Recorder rec(dir.file("s.cdsession"), small_config());
  StepRecord r;
  r.resize(kK, kA, kS + 1);
  EXPECT_FALSE(rec.push(r));
  const RecorderStatus st = rec.status();
  EXPECT_FALSE(st.ok);
  EXPECT_EQ(st.rejected, 1u);
  EXPECT_NE(st.message.find("sizes differ"), std::string::npos) << st.message;
}

TEST(Recorder, CommitsEveryBatchPeriodWithoutFlush) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  Recorder rec(path, small_config());
  rec.begin_episode(info(0));
  StepRecord r;
  r.resize(kK, kA, kS);
  for (int s = 0; s < 50; ++s) {
    test::fill_known_step(r, 0, s);
    rec.push(r);
  }
  // A second reader (as `cubedagger inspect` on a live session) sees the steps arrive.
  std::int64_t seen = 0;
  for (int i = 0; i < 200 && seen < 50; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    SessionStore live(path, OpenMode::kReadOnly);
    seen = live.step_count(0);
  }
  EXPECT_EQ(seen, 50);
}

TEST(Recorder, ReopeningContinuesTheEpisodeNumbering) {
  TempDir dir;
  const std::string path = dir.file("s.cdsession");
  StepRecord r;
  r.resize(kK, kA, kS);
  {
    Recorder rec(path, small_config());
    for (int e = 0; e < 2; ++e) {
      rec.begin_episode(info(e));
      test::fill_known_step(r, e, 0);
      rec.push(r);
      rec.end_episode(e, "success", 0);
    }
  }
  Recorder rec(path, small_config());
  EXPECT_EQ(rec.first_free_episode(), 2);
}

TEST(Recorder, BadConfigurationIsRefused) {
  TempDir dir;
  RecorderConfig c = small_config();
  c.state_dim = 0;
  try {
    Recorder rec(dir.file("s.cdsession"), c);
    FAIL();
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find("state_dim"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cubedagger::record
