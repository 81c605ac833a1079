// Argument parsing, CSV tables and the study's statistics (no simulation needed).

#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <clocale>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "args.hpp"
#include "cubedagger/study/study.hpp"
#include "cubedagger/study/table.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call
namespace {

namespace fs = std::filesystem;

ArgParser make_parser() {
  ArgParser p("demo", "A demo command.");
  p.option("task", "TASK", "the task", "", true)
      .option("episodes", "N", "episodes", "20")
      .option("list", "LIST", "a list", "a,b")
      .flag("force", "force it")
      .positional("DIR", "a directory", false);
  return p;
}

TEST(CliArgs, ParsesOptionsFlagsAndPositionals) {
  auto p = make_parser();
  ASSERT_TRUE(p.parse({"--task", "pendulum", "--episodes=7", "--force", "out"}));
  EXPECT_EQ(p.get("task"), "pendulum");
  EXPECT_EQ(p.get_int("episodes", 1, 100), 7);
  EXPECT_TRUE(p.flag_set("force"));
  EXPECT_EQ(p.get("DIR"), "out");
  EXPECT_TRUE(p.given("episodes"));
  EXPECT_FALSE(p.given("list"));
  EXPECT_EQ(p.get_list("list"), (std::vector<std::string>{"a", "b"}));
}

TEST(CliArgs, DefaultsApplyWhenNotGiven) {
  auto p = make_parser();
  ASSERT_TRUE(p.parse({"--task", "x"}));
  EXPECT_EQ(p.get_int("episodes", 1, 100), 20);
  EXPECT_FALSE(p.flag_set("force"));
}

TEST(CliArgs, HelpReturnsFalseAndListsOptions) {
  auto p = make_parser();
  testing::internal::CaptureStdout();
  EXPECT_FALSE(p.parse({"--help"}));
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("--episodes N"), std::string::npos);
  EXPECT_NE(out.find("[default: 20]"), std::string::npos);
  EXPECT_NE(out.find("(required)"), std::string::npos);
}

TEST(CliArgs, RejectsBadCommandLines) {
  {
    auto p = make_parser();
    EXPECT_THROW(p.parse({"--task", "x", "--bogus", "1"}), UsageError);
  }
  {
    auto p = make_parser();
    EXPECT_THROW(p.parse({"--episodes", "3"}), UsageError);  // --task missing
  }
  {
    auto p = make_parser();
    EXPECT_THROW(p.parse({"--task"}), UsageError);  // value missing
  }
  {
    auto p = make_parser();
    EXPECT_THROW(p.parse({"--task", "x", "--force=yes"}), UsageError);
  }
  {
    auto p = make_parser();
    EXPECT_THROW(p.parse({"--task", "x", "a", "b"}), UsageError);  // one positional only
  }
  {
    auto p = make_parser();
    ASSERT_TRUE(p.parse({"--task", "x", "--episodes", "3x"}));
    EXPECT_THROW(p.get_int("episodes", 1, 100), UsageError);
  }
  {
    auto p = make_parser();
    ASSERT_TRUE(p.parse({"--task", "x", "--episodes", "0"}));
    try {
      p.get_int("episodes", 1, 100);
      FAIL() << "no error for an out-of-range value";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("between 1 and 100"), std::string::npos);
    }
  }
  {
    auto p = make_parser();
    ASSERT_TRUE(p.parse({"--task", "x", "--list", "a,,b"}));
    EXPECT_THROW(p.get_list("list"), UsageError);
  }
  {
    auto p = make_parser();
    ASSERT_TRUE(p.parse({"--task", "pendulum"}));
    EXPECT_EQ(p.get_choice("task", {"scoop", "pendulum"}), "pendulum");
    try {
      p.get_choice("task", {"scoop", "pusher", "hexaant"});
      FAIL() << "a value outside the choices was accepted";
    } catch (const UsageError& e) {
      EXPECT_EQ(std::string(e.what()), "--task must be scoop, pusher or hexaant, not 'pendulum'");
    }
  }
}

// The process's locale is set to German (decimal comma) for the scope of the object, as a Qt
// program's QApplication does from the environment; the C locale again afterwards.
class GermanNumbers {
 public:
  GermanNumbers() : ok_(std::setlocale(LC_ALL, "de_DE.UTF-8") != nullptr) {}
  ~GermanNumbers() { std::setlocale(LC_ALL, "C"); }
  bool ok() const { return ok_; }

 private:
  bool ok_;
};

TEST(CliArgs, NumbersReadTheSameUnderALocaleWithADecimalComma) {
  const GermanNumbers german;
  ASSERT_TRUE(german.ok())
      << "the locale de_DE.UTF-8 is missing (scripts/install-deps.sh makes it)";
  auto p = make_parser();
  p.option("rate", "X", "a number", "0.5");
  ASSERT_TRUE(p.parse({"--task", "x", "--episodes", "+7"}));
  EXPECT_DOUBLE_EQ(p.get_double("rate", 0, 1), 0.5);
  EXPECT_EQ(p.get_int("episodes", 1, 100), 7);
  double v = 0;
  EXPECT_TRUE(parse_double("-1.25e-3", v));
  EXPECT_DOUBLE_EQ(v, -1.25e-3);
  EXPECT_TRUE(parse_double("+2.5", v));
  EXPECT_DOUBLE_EQ(v, 2.5);
  EXPECT_FALSE(parse_double("0,5", v));  // the comma is never a decimal point
  EXPECT_FALSE(parse_double("+-1", v));
  EXPECT_FALSE(parse_double("1.5x", v));
  EXPECT_FALSE(parse_double("", v));
  EXPECT_FALSE(parse_double("1e999", v));  // out of range
  long long n = 0;
  EXPECT_TRUE(parse_int("-42", n));
  EXPECT_EQ(n, -42);
  EXPECT_FALSE(parse_int("4.2", n));
  EXPECT_FALSE(parse_int("99999999999999999999", n));
}

TEST(CliArgs, GuardedMapsErrorsToExitCodes) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(guarded("demo", []() -> int { throw UsageError("bad flag"); }), 2);
  EXPECT_EQ(guarded("demo", []() -> int { throw std::runtime_error("disk on fire"); }), 1);
  EXPECT_EQ(guarded("demo", [] { return 0; }), 0);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("cubedagger demo: error: bad flag"), std::string::npos);
  EXPECT_NE(err.find("Try 'cubedagger demo --help'"), std::string::npos);
  EXPECT_NE(err.find("disk on fire"), std::string::npos);
}

class TempDir : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cubedagger-args-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

using CliTable = TempDir;

TEST_F(CliTable, RoundTripsThroughCsv) {
  Table t({"a", "b"});
  t.add_row({"1", fmt(0.25)});
  t.add_row({"2", fmt(-3.5)});
  write_text_atomic(dir_ / "t.csv", t.to_csv());
  const Table r = Table::read(dir_ / "t.csv", {"a", "b"});
  ASSERT_EQ(r.rows(), 2u);
  EXPECT_DOUBLE_EQ(r.number(1, "b"), -3.5);
  EXPECT_EQ(r.column("a"), (std::vector<double>{1, 2}));
  EXPECT_FALSE(fs::exists(dir_ / ("t.csv.tmp-" + std::to_string(::getpid()))));
}

TEST_F(CliTable, NamesTheProblemInBadFiles) {
  {
    std::ofstream(dir_ / "short.csv") << "a,b\n1,2\n3\n";
    try {
      Table::read(dir_ / "short.csv");
      FAIL();
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("short.csv:3"), std::string::npos) << e.what();
    }
  }
  {
    std::ofstream(dir_ / "cols.csv") << "a,b\n1,2\n";
    EXPECT_THROW(Table::read(dir_ / "cols.csv", {"score"}), std::runtime_error);
  }
  {
    std::ofstream(dir_ / "nan.csv") << "a\nhello\n";
    const Table t = Table::read(dir_ / "nan.csv");
    EXPECT_THROW(t.number(0, "a"), std::runtime_error);
  }
  std::ofstream(dir_ / "empty.csv");
  EXPECT_THROW(Table::read(dir_ / "empty.csv"), std::runtime_error);
  EXPECT_THROW(Table::read(dir_ / "missing.csv"), std::runtime_error);
}

TEST(CliStudy, StatisticsAndNormalisation) {
  const Stat s = stat_of({1.0, 2.0, 3.0, std::nan("")});
  EXPECT_EQ(s.n, 3);
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
  EXPECT_DOUBLE_EQ(s.std, 1.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 3.0);
  EXPECT_EQ(stat_of({5.0}).std, 0.0);
  EXPECT_DOUBLE_EQ(normalise(-50, -100, 0), 0.5);  // negative rewards work too
  EXPECT_DOUBLE_EQ(normalise(300, 0, 200), 1.5);
  EXPECT_TRUE(std::isnan(normalise(1, 2, 2)));
}

TEST(CliStudy, PresetsAndJobs) {
  const SweepPlan q = preset_plan("quick");
  EXPECT_EQ(q.methods, paper_conditions());
  EXPECT_EQ(q.seeds.size(), 3u);
  EXPECT_EQ(q.tasks, (std::vector<std::string>{"pusher", "halfcheetah-headstand", "hexaant"}));
  EXPECT_EQ(preset_plan("full").seeds.size(), 21u);
  EXPECT_THROW(preset_plan("huge"), UsageError);
  const auto jobs = plan_jobs(q, "/study");
  EXPECT_EQ(jobs.size(), 3u * 2u + 5u * 3u * 3u);
  EXPECT_EQ(jobs.back().out, fs::path("/study/runs/hexaant/C3/seed-2"));
  EXPECT_EQ(shell_command("cubedagger", {"run", "--out", "my dir", "it's"}),
            "cubedagger run --out 'my dir' 'it'\\''s'");
}

TEST(CliStudy, PresetsUseNoInputNormalisationAndRecordTheChoice) {
  SweepPlan plan = preset_plan("quick");
  EXPECT_EQ(plan.departures.normalization, InputNormalization::kNone);
  EXPECT_TRUE(plan.departures.is_default());
  for (const auto& j : plan_jobs(plan, "/study"))
    for (const auto& a : j.args) EXPECT_NE(a, "--normalization") << j.label;
  EXPECT_NE(plan_to_json(plan).find("\"normalization\": \"none\""), std::string::npos);

  plan.departures.normalization = InputNormalization::kEveryEpoch;
  plan.departures.normalization_floor = 0.01;
  EXPECT_FALSE(plan.departures.is_default());
  const auto jobs = plan_jobs(plan, "/study");
  const auto& args = jobs.back().args;  // a learning run
  const auto it = std::find(args.begin(), args.end(), "--normalization");
  ASSERT_NE(it, args.end());
  EXPECT_EQ(*(it + 1), "every-epoch");
  const auto fl = std::find(args.begin(), args.end(), "--normalization-floor");
  ASSERT_NE(fl, args.end());
  EXPECT_EQ(std::stod(*(fl + 1)), 0.01);
  EXPECT_NE(plan_to_json(plan).find("\"normalization\": \"every-epoch\""), std::string::npos);
}

TEST(CliStudy, AStudyDirectoryKeepsItsNormalisation) {
  const fs::path dir =
      fs::temp_directory_path() / ("cubedagger-plan-norm-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SweepPlan plan = preset_plan("quick");
  write_or_check_plan(plan, dir);
  SweepPlan other = plan;
  other.departures.normalization = InputNormalization::kEveryEpoch;
  try {
    write_or_check_plan(other, dir);
    ADD_FAILURE() << "a study with another normalisation was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("normalization = none"), std::string::npos) << e.what();
  }
  // A study written before the choice existed was fitted at every epoch: resuming it with the
  // new default is refused, resuming it with every-epoch is not.
  std::string old = read_text(dir / "study.json");
  const auto at = old.find("\"normalization\"");
  ASSERT_NE(at, std::string::npos);
  old.erase(at, old.find('\n', at) + 1 - at);
  write_text_atomic(dir / "study.json", old);
  EXPECT_THROW(write_or_check_plan(plan, dir), std::runtime_error);
  EXPECT_NO_THROW(write_or_check_plan(other, dir));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cubedagger::cli
