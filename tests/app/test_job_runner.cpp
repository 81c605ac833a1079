// The study's job runner: order of starting, the bound on jobs at once, failures that leave the
// others going, a throw that stops the runner, and the processes a sweep waits for.

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "cubedagger/study/job_runner.hpp"

namespace cubedagger::study {
namespace {

namespace fs = std::filesystem;

TEST(JobRunner, RunsEveryJobOnceAndAtMostSoManyAtATime) {
  std::atomic<int> running{0}, most{0};
  std::mutex mutex;
  std::multiset<std::size_t> ran, finished;
  const auto failures = run_jobs(
      12, 3,
      [&](std::size_t k) {
        const int now = ++running;
        int seen = most.load();
        while (now > seen && !most.compare_exchange_weak(seen, now)) {
        }
        {
          std::lock_guard<std::mutex> lock(mutex);
          ran.insert(k);
        }
        // Long enough that the three threads overlap (the bound is then reached, not assumed).
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        --running;
        return std::string();
      },
      [&](std::size_t k, const std::string& why) {
        EXPECT_TRUE(why.empty());
        finished.insert(k);  // on_finished is called one at a time: no lock needed
      });
  EXPECT_TRUE(failures.empty());
  EXPECT_LE(most.load(), 3);
  EXPECT_GE(most.load(), 1);
  std::multiset<std::size_t> all;
  for (std::size_t k = 0; k < 12; ++k) all.insert(k);
  EXPECT_EQ(ran, all);
  EXPECT_EQ(finished, all);
}

TEST(JobRunner, OneAtATimeStartsThemInOrder) {
  std::vector<std::size_t> order;
  run_jobs(5, 1, [&](std::size_t k) {
    order.push_back(k);
    return std::string();
  });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
}

TEST(JobRunner, AFailedJobLeavesTheOthersGoing) {
  std::atomic<int> ran{0};
  const auto failures = run_jobs(6, 2, [&](std::size_t k) {
    ++ran;
    return k % 2 == 1 ? "odd " + std::to_string(k) : std::string();
  });
  EXPECT_EQ(ran.load(), 6);
  ASSERT_EQ(failures.size(), 3u);
  std::set<std::size_t> failed;
  for (const auto& f : failures) {
    EXPECT_EQ(f.why, "odd " + std::to_string(f.index));
    failed.insert(f.index);
  }
  EXPECT_EQ(failed, (std::set<std::size_t>{1, 3, 5}));
}

TEST(JobRunner, AThrowStartsNoFurtherJobsAndIsRethrown) {
  std::vector<std::size_t> started;
  try {
    run_jobs(6, 1, [&](std::size_t k) -> std::string {
      started.push_back(k);
      if (k == 2) throw std::runtime_error("trial 2 broke");
      return {};
    });
    FAIL() << "run_jobs returned";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "trial 2 broke");
  }
  EXPECT_EQ(started, (std::vector<std::size_t>{0, 1, 2}));
}

TEST(JobRunner, NoJobsAndABadBoundRunNothing) {
  int ran = 0;
  EXPECT_TRUE(run_jobs(0, 4, [&](std::size_t) {
                ++ran;
                return std::string();
              }).empty());
  EXPECT_EQ(ran, 0);
  // A bound below one runs them one at a time.
  EXPECT_TRUE(run_jobs(2, 0, [&](std::size_t) {
                ++ran;
                return std::string();
              }).empty());
  EXPECT_EQ(ran, 2);
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("cubedagger_job_runner_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(JobRunner, ProcessWritesItsOutputAndErrorsToTheLog) {
  const fs::path d = temp_dir("log");
  const fs::path log = d / "logs" / "one.log";  // the folder is made
  const ProcessExit x = run_process("/bin/sh", {"-c", "echo out; echo err >&2; exit 3"}, log);
  EXPECT_EQ(x.exit_code, 3);
  EXPECT_EQ(x.signal, 0);
  EXPECT_FALSE(x.ok());
  EXPECT_EQ(read(log), "out\nerr\n");
  EXPECT_TRUE(run_process("/bin/sh", {"-c", "true"}, log).ok());
  EXPECT_EQ(read(log), "");  // truncated
  fs::remove_all(d);
}

TEST(JobRunner, ProcessKilledBySignalSaysWhich) {
  const fs::path d = temp_dir("signal");
  const ProcessExit x = run_process("/bin/sh", {"-c", "kill -TERM $$"}, d / "k.log");
  EXPECT_EQ(x.exit_code, -1);
  EXPECT_EQ(x.signal, SIGTERM);
  EXPECT_FALSE(x.ok());
  fs::remove_all(d);
}

TEST(JobRunner, ProcessThatCannotStartNamesTheExecutable) {
  const fs::path d = temp_dir("missing");
  try {
    run_process((d / "no-such-program").string(), {}, d / "m.log");
    FAIL() << "started";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot start " + (d / "no-such-program").string()),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace cubedagger::study
