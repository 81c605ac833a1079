// End-to-end learning runs of every method on the small pendulum task, the evaluation of the
// trained policy, and the error paths of `run` and `eval`.

#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "commands.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/sim/tasks.hpp"
#include "cubedagger/study/run_loop.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call
namespace {

namespace fs = std::filesystem;

class CliRun : public testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("cubedagger-run-" + std::to_string(::getpid()) + "-" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Run a sub-command, capturing its stderr into err_.
  int call(int (*fn)(const Args&), const Args& args) {
    testing::internal::CaptureStderr();
    testing::internal::CaptureStdout();
    const int rc = fn(args);
    err_ = testing::internal::GetCapturedStderr();
    out_ = testing::internal::GetCapturedStdout();
    return rc;
  }

  Args short_run(const std::string& method, const fs::path& out, const std::string& seed = "0") {
    return {"--task",     "pendulum",   "--method",    method, "--seed",          seed,
            "--episodes", "2",          "--max-steps", "60",   "--eval-episodes", "1",
            "--out",      out.string(), "--quiet"};
  }

  fs::path dir_;
  std::string err_, out_;
};

TEST_F(CliRun, EveryMethodRunsEndToEndOnPendulum) {
  for (const std::string method : {"EV1", "EV2", "C1", "C2", "C3", "BC", "DAgger", "HG-DAgger"}) {
    SCOPED_TRACE(method);
    const fs::path out = dir_ / method;
    ASSERT_EQ(call(cmd_run, short_run(method, out)), 0) << err_;
    ASSERT_TRUE(run_is_done(out));
    const Table m = Table::read(out / "metrics.csv", metrics_header());
    ASSERT_EQ(m.rows(), 2u);
    for (std::size_t r = 0; r < m.rows(); ++r) {
      EXPECT_EQ(m.number(r, "steps"), 60);
      EXPECT_TRUE(std::isfinite(m.number(r, "score")));
      EXPECT_GE(m.number(r, "diff"), 0.0);
      EXPECT_GE(m.number(r, "expert_share"), 0.0);
      EXPECT_LE(m.number(r, "expert_share"), 1.0 + 1e-9);
      EXPECT_GT(m.number(r, "steps_per_s"), 0.0);
    }
    EXPECT_EQ(m.number(1, "dataset_rows"), 120);
    const Table e = Table::read(out / "eval.csv", eval_header());
    ASSERT_EQ(e.rows(), 2u);  // one clean, one disturbed
    EXPECT_EQ(e.number(0, "disturbed"), 0);
    EXPECT_EQ(e.number(1, "disturbed"), 1);
    const PolicyFile pf = load_policy_file((out / "policy.cdp").string());
    EXPECT_EQ(pf.policy.config().heads, 10);
    // The trained policy deploys alone through `eval`.
    ASSERT_EQ(call(cmd_eval, {"--policy", (out / "policy.cdp").string(), "--episodes", "1",
                              "--max-steps", "40", "--quiet"}),
              0)
        << err_;
    EXPECT_NE(out_.find("disturbed"), std::string::npos);
  }
  // BC lets the expert act always: its Diff is zero and its expert share one.
  const Table bc = Table::read(dir_ / "BC" / "metrics.csv");
  EXPECT_NEAR(bc.number(0, "diff"), 0.0, 1e-12);
  EXPECT_NEAR(bc.number(0, "expert_share"), 1.0, 1e-12);
}

namespace {
// An "expert" that answers with what a copy of the trained policy deploys on the same state.
class PolicyMirror final : public Expert {
 public:
  explicit PolicyMirror(std::unique_ptr<Engine> engine) : engine_(std::move(engine)) {}
  std::string name() const override { return "mirror"; }
  void reset() override { engine_->begin_episode(); }
  void act(const VecF& obs, Vec& action) override {
    action = engine_->deploy_step(obs.data()).executed;
  }

 private:
  std::unique_ptr<Engine> engine_;
};
class ZeroLabel final : public Expert {
 public:
  std::string name() const override { return "zero"; }
  void act(const VecF&, Vec& action) override { action.setZero(); }
};
}  // namespace

TEST_F(CliRun, ExpertLabelsMeasureTheFitOnTheStatesTheAgentSees) {
  ASSERT_EQ(call(cmd_run, short_run("BC", dir_ / "bc")), 0) << err_;
  const Table m = Table::read(dir_ / "bc" / "metrics.csv", {"agent_diff"});
  // The untrained policy's proposals differ from the expert's actions it is trained on.
  EXPECT_GT(m.number(0, "agent_diff"), 0.0);
  EXPECT_TRUE(std::isfinite(m.number(1, "agent_diff")));
  const Table e = Table::read(dir_ / "bc" / "eval.csv", {"expert_diff"});
  for (std::size_t r = 0; r < e.rows(); ++r) EXPECT_GT(e.number(r, "expert_diff"), 0.0);
  EXPECT_NE(out_.find("mean |a - a^expert|: alone on its own states"), std::string::npos) << out_;

  // The labels are the labeller's: a copy of the policy itself disagrees by exactly 0, the zero
  // action by the mean |a| of the actions; neither changes what the policy does.
  const PolicyFile file = load_policy_file((dir_ / "bc" / "policy.cdp").string());
  auto env = sim::make_task("pendulum");
  auto run = [&](Expert* labeller) {
    auto engine = engine_for_policy(file, *env, "test", Departures{});
    return evaluate(*env, Actor::kPolicy, engine.get(), labeller, 3, 2, 50, true, false);
  };
  const auto unlabelled = run(nullptr);
  PolicyMirror mirror(engine_for_policy(file, *env, "test", Departures{}));
  const auto mirrored = run(&mirror);
  ZeroLabel zero;
  const auto zeroed = run(&zero);
  ASSERT_EQ(unlabelled.size(), 2u);
  for (std::size_t i = 0; i < unlabelled.size(); ++i) {
    EXPECT_TRUE(std::isnan(unlabelled[i].expert_diff));
    EXPECT_EQ(mirrored[i].expert_diff, 0.0);
    EXPECT_GT(zeroed[i].expert_diff, 0.0);
    EXPECT_EQ(mirrored[i].score, unlabelled[i].score);
    EXPECT_EQ(zeroed[i].score, unlabelled[i].score);
  }
  // The baselines have no labels.
  ASSERT_EQ(call(cmd_eval, {"--task", "pendulum", "--actor", "zero", "--episodes", "1",
                            "--max-steps", "20", "--out", (dir_ / "z").string(), "--quiet"}),
            0)
      << err_;
  const Table z = Table::read(dir_ / "z" / "eval.csv", {"expert_diff", "action_change"});
  EXPECT_EQ(z.cell(0, "expert_diff"), "nan");
  EXPECT_EQ(z.number(0, "action_change"), 0.0);  // the zero action never changes
  // The swing-up expert changes its torque from step to step.
  ASSERT_EQ(call(cmd_eval, {"--task", "pendulum", "--actor", "expert", "--episodes", "1",
                            "--max-steps", "40", "--out", (dir_ / "x").string(), "--quiet"}),
            0)
      << err_;
  EXPECT_GT(Table::read(dir_ / "x" / "eval.csv", {"action_change"}).number(0, "action_change"),
            0.0);
}

TEST_F(CliRun, SameSeedGivesTheSameRun) {
  ASSERT_EQ(call(cmd_run, short_run("C3", dir_ / "a", "5")), 0) << err_;
  ASSERT_EQ(call(cmd_run, short_run("C3", dir_ / "b", "5")), 0) << err_;
  ASSERT_EQ(call(cmd_run, short_run("C3", dir_ / "c", "6")), 0) << err_;
  const auto a = Table::read(dir_ / "a" / "metrics.csv").column("score");
  const auto b = Table::read(dir_ / "b" / "metrics.csv").column("score");
  const auto c = Table::read(dir_ / "c" / "metrics.csv").column("score");
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST_F(CliRun, DisturbanceChangesTheEvaluation) {
  EXPECT_EQ(call(cmd_eval, {"--task", "pendulum", "--actor", "expert", "--episodes", "3",
                            "--max-steps", "100", "--out", (dir_ / "x").string(), "--quiet"}),
            0)
      << err_;
  const Table e = Table::read(dir_ / "x" / "eval.csv", eval_header());
  ASSERT_EQ(e.rows(), 6u);
  double replaced = 0, clean_replaced = 0;
  for (std::size_t r = 0; r < e.rows(); ++r) {
    (e.number(r, "disturbed") ? replaced : clean_replaced) += e.number(r, "disturbed_entries");
  }
  EXPECT_EQ(clean_replaced, 0);
  // 3 x 100 steps x |A| entries at 5 %: about 15 |A| replacements, never zero in practice.
  EXPECT_GT(replaced, 3);
}

TEST_F(CliRun, InputNormalisationIsChosenAndRecorded) {
  // Default: none (the paper's), recorded in run.json; the trained policy's input map is the
  // identity.
  ASSERT_EQ(call(cmd_run, short_run("BC", dir_ / "none")), 0) << err_;
  const std::string none_json = read_text(dir_ / "none" / "run.json");
  EXPECT_NE(none_json.find("\"normalization\": \"none\""), std::string::npos) << none_json;
  const PolicyFile plain = load_policy_file((dir_ / "none" / "policy.cdp").string());
  EXPECT_TRUE(plain.policy.input_mean().isZero());
  EXPECT_TRUE(plain.policy.input_inv_std().isOnes());

  // every-epoch with a floor: recorded, and the policy carries a fitted (non-identity) map.
  Args fitted = short_run("BC", dir_ / "fitted");
  fitted.insert(fitted.end(), {"--normalization", "every-epoch", "--normalization-floor", "0.01"});
  ASSERT_EQ(call(cmd_run, fitted), 0) << err_;
  const std::string fitted_json = read_text(dir_ / "fitted" / "run.json");
  EXPECT_NE(fitted_json.find("\"normalization\": \"every-epoch\""), std::string::npos)
      << fitted_json;
  EXPECT_NE(fitted_json.find("\"normalization_floor\": 0.01"), std::string::npos) << fitted_json;
  const PolicyFile f = load_policy_file((dir_ / "fitted" / "policy.cdp").string());
  EXPECT_FALSE(f.policy.input_mean().isZero());
  EXPECT_LE(f.policy.input_inv_std().maxCoeff(), 100.0f + 1e-3f);  // 1 / floor
  // The two runs act differently (same seed, same data collection: BC's expert acts).
  EXPECT_NE(read_text(dir_ / "none" / "eval.csv"), read_text(dir_ / "fitted" / "eval.csv"));
}

TEST_F(CliRun, MalformedNormalisationIsAUsageErrorNamingTheChoices) {
  Args bad = short_run("BC", dir_ / "x");
  bad.insert(bad.end(), {"--normalization", "sometimes"});
  EXPECT_EQ(call(cmd_run, bad), 2);
  EXPECT_NE(err_.find("sometimes"), std::string::npos) << err_;
  EXPECT_NE(err_.find("every-epoch"), std::string::npos) << err_;
  EXPECT_NE(err_.find("first-epoch"), std::string::npos) << err_;
  Args floor = short_run("BC", dir_ / "x");
  floor.insert(floor.end(), {"--normalization", "every-epoch", "--normalization-floor", "0"});
  EXPECT_EQ(call(cmd_run, floor), 2);
  EXPECT_NE(err_.find("--normalization-floor must be between"), std::string::npos) << err_;
  Args useless = short_run("BC", dir_ / "x");
  useless.insert(useless.end(), {"--normalization-floor", "0.01"});
  EXPECT_EQ(call(cmd_run, useless), 2);
  EXPECT_NE(err_.find("no effect with --normalization none"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(CliRun, UnknownTaskOrMethodIsAUsageError) {
  EXPECT_EQ(
      call(cmd_run, {"--task", "moon-lander", "--method", "C3", "--out", (dir_ / "x").string()}),
      2);
  EXPECT_NE(err_.find("unknown task 'moon-lander'"), std::string::npos) << err_;
  EXPECT_NE(err_.find("pendulum"), std::string::npos) << err_;  // lists the known ones
  EXPECT_EQ(call(cmd_run, {"--task", "pendulum", "--method", "C4", "--out", (dir_ / "x").string()}),
            2);
  EXPECT_NE(err_.find("unknown method 'C4'"), std::string::npos) << err_;
  EXPECT_NE(err_.find("EV1"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(CliRun, BadArgumentsAreUsageErrors) {
  EXPECT_EQ(call(cmd_run, {"--task", "pendulum", "--method", "C3"}), 2);
  EXPECT_NE(err_.find("missing option --out"), std::string::npos) << err_;
  EXPECT_EQ(
      call(cmd_run, {"--task", "pendulum", "--method", "C3", "--out", "x", "--episodes", "many"}),
      2);
  EXPECT_NE(err_.find("--episodes expects an integer"), std::string::npos) << err_;
  EXPECT_EQ(
      call(cmd_run, {"--task", "pendulum", "--method", "C3", "--out", "x", "--episodes", "0"}), 2);
  EXPECT_EQ(call(cmd_run, {"--task", "pendulum", "--method", "C3", "--out", "x", "--speed", "11"}),
            2);
  EXPECT_NE(err_.find("unknown option '--speed'"), std::string::npos) << err_;
  // An existing output directory is not overwritten without --force.
  fs::create_directories(dir_ / "exists");
  EXPECT_EQ(
      call(cmd_run, {"--task", "pendulum", "--method", "C3", "--out", (dir_ / "exists").string()}),
      2);
  EXPECT_NE(err_.find("already exists"), std::string::npos) << err_;
  EXPECT_EQ(call(cmd_eval, {"--task", "pendulum"}), 2);  // no --policy and no --actor
  EXPECT_EQ(call(cmd_eval, {"--task", "pendulum", "--actor", "robot"}), 2);
  EXPECT_EQ(call(cmd_eval, {"--task", "pendulum", "--actor", "expert", "--variants", "windy"}), 2);
  EXPECT_EQ(call(cmd_run, {"--help"}), 0);
  EXPECT_NE(out_.find("--method METHOD"), std::string::npos);
}

TEST_F(CliRun, BadPolicyFileIsRefusedWithItsName) {
  const fs::path bad = dir_ / "garbage.cdp";
  std::ofstream(bad) << "this is not a policy";
  EXPECT_EQ(call(cmd_eval, {"--task", "pendulum", "--policy", bad.string(), "--quiet"}), 1);
  EXPECT_NE(err_.find("garbage.cdp"), std::string::npos) << err_;
  EXPECT_EQ(
      call(cmd_eval, {"--task", "pendulum", "--policy", (dir_ / "none.cdp").string(), "--quiet"}),
      1);
  EXPECT_NE(err_.find("no such file"), std::string::npos) << err_;
  // A truncated real policy file is refused too.
  ASSERT_EQ(call(cmd_run, short_run("EV2", dir_ / "ok")), 0) << err_;
  const std::string bytes = read_text(dir_ / "ok" / "policy.cdp");
  std::ofstream(dir_ / "cut.cdp", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_EQ(
      call(cmd_eval, {"--task", "pendulum", "--policy", (dir_ / "cut.cdp").string(), "--quiet"}),
      1);
  EXPECT_NE(err_.find("cut.cdp"), std::string::npos) << err_;
}

TEST_F(CliRun, PhysicsErrorMidRunIsReportedAndLeavesNoPartialResults) {
  // The pendulum's model with an absurd motor gear: the first steps diverge.
  std::string model = read_text(fs::path(CUBEDAGGER_RESOURCE_DIR) / "models" / "pendulum.xml");
  const auto pos = model.find("gear=\"1\"");
  ASSERT_NE(pos, std::string::npos);
  model.replace(pos, 8, "gear=\"1e25\"");
  const fs::path bad = dir_ / "unstable_pendulum.xml";
  std::ofstream(bad) << model;
  const fs::path out = dir_ / "run";
  Args args = short_run("C3", out);
  args.push_back("--model");
  args.push_back(bad.string());
  EXPECT_EQ(call(cmd_run, args), 1);
  EXPECT_NE(err_.find("simulation failed in training episode 0"), std::string::npos) << err_;
  EXPECT_NE(err_.find("MuJoCo"), std::string::npos) << err_;
  EXPECT_NE(err_.find("nothing was written"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

}  // namespace
}  // namespace cubedagger::cli
