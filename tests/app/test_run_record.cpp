// `cubedagger run --record FILE` and `--resume FILE`, end to end through the built executable:
// the recorded session is inspected and replayed by `cubedagger inspect` and `replay`, resumed to
// more episodes, and every refused combination names the problem.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cubedagger/record/session_store.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::study {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxSteps = 40;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string quoted(const std::string& s) {
  std::ostringstream out;
  out << '\'';
  for (char c : s) {
    if (c == '\'')
      out << "'\\''";
    else
      out << c;
  }
  out << '\'';
  return out.str();
}

class RunRecord : public testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("cubedagger-runrec-" + std::to_string(::getpid()) + "-" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Run the `cubedagger` executable with `args`; its stdout goes to out_, stderr to err_.
  int exe(const std::vector<std::string>& args) {
    std::ostringstream cmd;
    cmd << quoted(CUBEDAGGER_CLI_EXE);
    for (const auto& a : args) cmd << ' ' << quoted(a);
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    cmd << " >" << quoted(out.string()) << " 2>" << quoted(err.string());
    const int status = std::system(cmd.str().c_str());
    out_ = read_text(out);
    err_ = read_text(err);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  std::vector<std::string> run_args(const std::string& out, int episodes,
                                    const std::vector<std::string>& extra) {
    std::vector<std::string> a = {"run",
                                  "--episodes",
                                  std::to_string(episodes),
                                  "--max-steps",
                                  std::to_string(kMaxSteps),
                                  "--eval-episodes",
                                  "1",
                                  "--out",
                                  (dir_ / out).string(),
                                  "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  /// Record a new session of `episodes` episodes of `method` on the pendulum.
  void record(const fs::path& session, const std::string& method, int episodes,
              const std::string& out) {
    ASSERT_EQ(
        exe(run_args(out, episodes,
                     {"--task", "pendulum", "--method", method, "--record", session.string()})),
        0)
        << err_;
  }

  fs::path dir_;
  std::string out_, err_;
};

TEST_F(RunRecord, RecordsInspectsReplaysAndResumes) {
  const fs::path session = dir_ / "s.cdsession";
  record(session, "C3", 3, "first");
  EXPECT_NE(out_.find("recorded 3 episodes (120 steps, 120 written)"), std::string::npos) << out_;

  ASSERT_EQ(exe({"inspect", session.string()}), 0) << err_;
  EXPECT_NE(out_.find("3 episodes, 120 steps"), std::string::npos) << out_;
  EXPECT_NE(out_.find("120 dataset rows, 3 policy snapshots"), std::string::npos) << out_;
  ASSERT_EQ(exe({"replay", session.string(), "--all"}), 0) << out_ << err_;
  EXPECT_NE(out_.find("replay reproduces the recorded executed actions"), std::string::npos);

  {  // the file against the run's own metrics
    const Table m = Table::read(dir_ / "first" / "metrics.csv", metrics_header());
    record::SessionStore store(session.string(), record::OpenMode::kReadOnly);
    const auto eps = store.episodes();
    ASSERT_EQ(eps.size(), 3u);
    for (std::size_t e = 0; e < eps.size(); ++e) {
      EXPECT_EQ(eps[e].episode, static_cast<std::int64_t>(e));
      EXPECT_EQ(eps[e].task, "pendulum");
      EXPECT_EQ(eps[e].method, "C3");
      EXPECT_TRUE(eps[e].ended);
      EXPECT_EQ(eps[e].outcome, "truncated");
      EXPECT_EQ(store.step_count(eps[e].episode), std::stoll(m.cell(e, "steps")));
      EXPECT_NEAR(eps[e].score, std::stod(m.cell(e, "score")), 1e-6);
    }
  }

  // Task, method and seed come from the session; the episode counter goes on at 3.
  ASSERT_EQ(exe(run_args("second", 5, {"--resume", session.string()})), 0) << err_;
  EXPECT_NE(out_.find("next episode 3"), std::string::npos) << out_;
  EXPECT_NE(out_.find("recorded 2 episodes (80 steps, 80 written)"), std::string::npos) << out_;
  const Table m2 = Table::read(dir_ / "second" / "metrics.csv", metrics_header());
  ASSERT_EQ(m2.rows(), 2u);
  EXPECT_EQ(m2.cell(0, "episode"), "3");
  EXPECT_EQ(m2.cell(1, "episode"), "4");
  EXPECT_EQ(m2.cell(1, "dataset_rows"), std::to_string(5 * kMaxSteps));  // restored + new rows

  ASSERT_EQ(exe({"inspect", session.string()}), 0) << err_;
  EXPECT_NE(out_.find("5 episodes, 200 steps"), std::string::npos) << out_;
  {
    record::SessionStore store(session.string(), record::OpenMode::kReadOnly);
    const auto eps = store.episodes();
    ASSERT_EQ(eps.size(), 5u);
    std::int64_t rows = 0;
    for (const auto& e : eps) {
      EXPECT_TRUE(e.ended);
      store.for_each_step(e.episode, [&](const record::StepRow& r) {
        EXPECT_EQ(r.record.episode, e.episode);
        rows += r.in_dataset ? 1 : 0;
      });
    }
    EXPECT_EQ(store.total_steps(), 5 * kMaxSteps);
    EXPECT_EQ(rows, store.total_steps());  // every simulated step had the expert's label
    EXPECT_EQ(store.policy_count(), 5);
  }
  ASSERT_EQ(exe({"replay", session.string(), "--all"}), 0) << out_ << err_;
}

TEST_F(RunRecord, ResumedRunActsAsTheUninterruptedOneOnTheNextEpisode) {
  // C2 has no exploration noise: with the policy and optimiser restored after 3 episodes, the
  // 4th episode is the uninterrupted run's, step for step.
  ASSERT_EQ(exe(run_args("whole", 4, {"--task", "pendulum", "--method", "C2", "--seed", "4"})), 0)
      << err_;
  const fs::path session = dir_ / "c2.cdsession";
  ASSERT_EQ(exe(run_args("part", 3,
                         {"--task", "pendulum", "--method", "C2", "--seed", "4", "--record",
                          session.string()})),
            0)
      << err_;
  ASSERT_EQ(exe(run_args("rest", 4, {"--resume", session.string(), "--seed", "4"})), 0) << err_;
  const Table whole = Table::read(dir_ / "whole" / "metrics.csv", metrics_header());
  const Table rest = Table::read(dir_ / "rest" / "metrics.csv", metrics_header());
  ASSERT_EQ(whole.rows(), 4u);
  ASSERT_EQ(rest.rows(), 1u);
  for (const char* col : {"episode", "steps", "score", "diff", "expert_share", "dataset_rows"})
    EXPECT_EQ(rest.cell(0, col), whole.cell(3, col)) << col;
}

TEST_F(RunRecord, ResumedRunKeepsTheSessionsNormalisation) {
  const fs::path session = dir_ / "fitted.cdsession";
  ASSERT_EQ(exe(run_args("part", 2,
                         {"--task", "pendulum", "--method", "BC", "--normalization", "every-epoch",
                          "--record", session.string()})),
            0)
      << err_;
  ASSERT_EQ(exe(run_args("rest", 3, {"--resume", session.string()})), 0) << err_;
  const std::string run = read_text(dir_ / "rest" / "run.json");
  EXPECT_NE(run.find("\"normalization\": \"every-epoch\""), std::string::npos) << run;
}

TEST_F(RunRecord, ResumedRunKeepsTheSessionsGateNormsMultiplierRateAndDeployment) {
  const fs::path session = dir_ / "departures.cdsession";
  ASSERT_EQ(exe(run_args("part", 2,
                         {"--task", "pendulum", "--method", "EV1", "--gate-norm", "max",
                          "--multiplier-lr-scale", "slow", "--deploy", "consensus", "--record",
                          session.string()})),
            0)
      << err_;
  ASSERT_EQ(exe(run_args("rest", 3, {"--resume", session.string()})), 0) << err_;
  const std::string run = read_text(dir_ / "rest" / "run.json");
  EXPECT_NE(run.find("\"gate_norm\": \"max\""), std::string::npos) << run;
  EXPECT_NE(run.find("\"multiplier_lr_scale\": 0.01"), std::string::npos) << run;
  EXPECT_NE(run.find("\"deployment\": \"consensus\""), std::string::npos) << run;
  // Another choice than the session's is refused, naming the session's.
  EXPECT_EQ(exe(run_args("x1", 3, {"--gate-norm", "ensembledagger", "--resume", session.string()})),
            2);
  EXPECT_NE(err_.find("with --gate-norm max, not ensembledagger"), std::string::npos) << err_;
  EXPECT_EQ(exe(run_args("x2", 3, {"--deploy", "mean", "--resume", session.string()})), 2);
  EXPECT_NE(err_.find("with --deploy consensus, not mean"), std::string::npos) << err_;
  EXPECT_EQ(exe(run_args("x3", 3, {"--multiplier-lr-scale", "1", "--resume", session.string()})),
            2);
  EXPECT_NE(err_.find("omit --multiplier-lr-scale to use the session's"), std::string::npos)
      << err_;
}

TEST_F(RunRecord, RefusesWhatCannotBeRecordedOrResumed) {
  const fs::path session = dir_ / "s.cdsession";
  record(session, "C3", 2, "first");

  // A new recording into a file that already holds episodes.
  EXPECT_EQ(exe(run_args("x1", 3,
                         {"--task", "pendulum", "--method", "C3", "--record", session.string()})),
            2);
  EXPECT_NE(err_.find("already holds 2 episodes; continue it with --resume"), std::string::npos)
      << err_;
  // Another method, task or seed than the session's.
  EXPECT_EQ(exe(run_args("x2", 3, {"--method", "C2", "--resume", session.string()})), 2);
  EXPECT_NE(err_.find("recorded with method 'C3', not 'C2'"), std::string::npos) << err_;
  EXPECT_EQ(exe(run_args("x3", 3, {"--task", "pusher", "--resume", session.string()})), 2);
  EXPECT_NE(err_.find("on task 'pendulum', not 'pusher'"), std::string::npos) << err_;
  EXPECT_EQ(exe(run_args("x4", 3, {"--seed", "9", "--resume", session.string()})), 2);
  EXPECT_NE(err_.find("with seed 0, not 9"), std::string::npos) << err_;
  EXPECT_EQ(
      exe(run_args("x4n", 3, {"--normalization", "every-epoch", "--resume", session.string()})), 2);
  EXPECT_NE(err_.find("with --normalization none, not every-epoch"), std::string::npos) << err_;
  // Nothing left to do.
  EXPECT_EQ(exe(run_args("x5", 2, {"--resume", session.string()})), 2);
  EXPECT_NE(err_.find("already holds 2 episodes; give --episodes more than that"),
            std::string::npos)
      << err_;
  // Both options, a missing file, a file that is not a session.
  EXPECT_EQ(exe(run_args("x6", 3,
                         {"--task", "pendulum", "--method", "C3", "--record",
                          (dir_ / "n.cdsession").string(), "--resume", session.string()})),
            2);
  EXPECT_NE(err_.find("give either --record FILE"), std::string::npos) << err_;
  EXPECT_EQ(exe(run_args("x7", 3, {"--resume", (dir_ / "missing.cdsession").string()})), 2);
  EXPECT_NE(err_.find("no such file (start a session with --record FILE)"), std::string::npos)
      << err_;
  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "not a session\n";
  EXPECT_EQ(exe(run_args("x8", 3, {"--resume", text.string()})), 1);
  EXPECT_NE(err_.find("is not a CubeDAgger session file"), std::string::npos) << err_;
  EXPECT_EQ(
      exe(run_args("x9", 3, {"--task", "pendulum", "--method", "C3", "--record", text.string()})),
      1);
  EXPECT_NE(err_.find("is not a CubeDAgger session file"), std::string::npos) << err_;
  EXPECT_EQ(read_text(text), "not a session\n");  // left untouched
  // Without --resume the task and method are required.
  EXPECT_EQ(exe(run_args("x10", 3, {"--method", "C3"})), 2);
  EXPECT_NE(err_.find("missing option --task TASK"), std::string::npos) << err_;

  for (const char* out : {"x1", "x2", "x3", "x4", "x5", "x6", "x7", "x8", "x9", "x10"})
    EXPECT_FALSE(fs::exists(dir_ / out)) << out;
  // The refusals left the session as it was.
  record::SessionStore store(session.string(), record::OpenMode::kReadOnly);
  EXPECT_EQ(store.episodes().size(), 2u);
  EXPECT_EQ(store.total_steps(), 2 * kMaxSteps);
}

}  // namespace
}  // namespace cubedagger::study
