// scripts/confirmatory-scoop.sh at toy sizes (--smoke): every cell is a resumable scoop-study
// study, finished cells and trials are never redone, an interrupted trial is, and the person's
// cells wait for its teacher-alone criteria.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>

namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ConfirmatoryScoop, RunsResumesAndRedoesOnlyAnInterruptedTrial) {
  const fs::path out = fs::temp_directory_path() / "cubedagger_confirmatory_scoop_test";
  fs::remove_all(out);
  const std::string script =
      std::string(CUBEDAGGER_TEST_DIR) + "/../../scripts/confirmatory-scoop.sh";
  const std::string cmd = script + " --smoke --jobs 1 --exe " + CUBEDAGGER_CLI_EXE +
                          " --person-exe " + CUBEDAGGER_PERSON_EXE + " --out " + out.string() +
                          " > " + out.string() + ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(out.string() + ".log");
  const std::string log = read_text(out / "progress.log");
  if (log.find("no EGL") != std::string::npos) GTEST_SKIP() << log;
  for (const char* cell : {"c3-expert", "ev1-expert", "c3-blind-expert"}) {
    EXPECT_TRUE(fs::exists(out / cell / "cell-done")) << cell << "\n" << log;
    EXPECT_TRUE(fs::exists(out / cell / "summary.md")) << cell;
  }
  EXPECT_TRUE(fs::exists(out / "c3-expert" / "C3_expert" / "trial_0" / "done"));
  EXPECT_TRUE(fs::exists(out / "ev1-expert" / "EV1_expert" / "trial_0" / "done"));
  const std::string options = read_text(out / "c3-expert" / "options.json");
  EXPECT_NE(options.find("\"control_features\": \"other-seed\""), std::string::npos) << options;
  EXPECT_NE(options.find("\"balls\": \"in-view\""), std::string::npos) << options;
  EXPECT_NE(options.find("\"seed\": 58307141"), std::string::npos) << options;
  EXPECT_NE(read_text(out / "c3-blind-expert" / "options.json").find("\"state\": \"blind\""),
            std::string::npos);
  // The person fails its criteria at these sizes: its cells are left out, and said to be.
  EXPECT_FALSE(fs::exists(out / "c3-person"));
  EXPECT_NE(log.find("c3-person: left out"), std::string::npos) << log;

  // Run again: nothing is redone.
  const fs::path c3 = out / "c3-expert" / "C3_expert" / "trial_0" / "tests.csv";
  const fs::path ev1 = out / "ev1-expert" / "EV1_expert" / "trial_0" / "tests.csv";
  const auto c3_stamp = fs::last_write_time(c3), ev1_stamp = fs::last_write_time(ev1);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(out.string() + ".log");
  EXPECT_EQ(fs::last_write_time(c3), c3_stamp);
  EXPECT_EQ(fs::last_write_time(ev1), ev1_stamp);

  // An interrupted cell (its trial unfinished): only that trial is run again.
  fs::remove(out / "c3-expert" / "cell-done");
  fs::remove(out / "c3-expert" / "C3_expert" / "trial_0" / "done");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(out.string() + ".log");
  EXPECT_TRUE(fs::exists(out / "c3-expert" / "C3_expert" / "trial_0" / "done"));
  EXPECT_NE(fs::last_write_time(c3), c3_stamp);
  EXPECT_EQ(fs::last_write_time(ev1), ev1_stamp);
  // The statistics read the cells the run wrote.
  const std::string stats = std::string(CUBEDAGGER_TEST_DIR) +
                            "/../../scripts/confirmatory-scoop-stats.py " + out.string() + " > " +
                            out.string() + ".stats 2>&1";
  ASSERT_EQ(std::system(stats.c_str()), 0) << read_text(out.string() + ".stats");
  EXPECT_NE(read_text(out.string() + ".stats").find("| c3-blind-expert | 1 |"), std::string::npos)
      << read_text(out.string() + ".stats");
  fs::remove_all(out);
  fs::remove(out.string() + ".log");
  fs::remove(out.string() + ".stats");
}

// The pre-registered test on known counts: 5 trials of 5 of 5 against 5 trials of 0 of 5 is the
// most extreme of the 252 splits on either side, p = 2 / 252.
TEST(ConfirmatoryScoop, StatisticsOnKnownCounts) {
  const fs::path out = fs::temp_directory_path() / "cubedagger_confirmatory_stats_test";
  fs::remove_all(out);
  for (const auto& [cell, dir, score] :
       {std::tuple{"c3-expert", "C3_expert", 3}, std::tuple{"ev1-expert", "EV1_expert", 1}}) {
    for (int t = 0; t < 5; ++t) {
      const fs::path trial = out / cell / dir / ("trial_" + std::to_string(t));
      fs::create_directories(trial);
      std::ofstream(trial / "done") << "wall_s 1\n";
      std::ofstream csv(trial / "tests.csv");
      csv << "after_episode,final,env_seed,steps,score,features_zeroed,label_error\n";
      for (int k = 0; k < 5; ++k)
        csv << "30,1," << k << ",100," << score << ",0,0.1\n30,1," << k << ",100,0,1,0.2\n";
    }
  }
  const std::string cmd = std::string(CUBEDAGGER_TEST_DIR) +
                          "/../../scripts/confirmatory-scoop-stats.py " + out.string() + " > " +
                          out.string() + ".stats 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(out.string() + ".stats");
  const std::string text = read_text(out.string() + ".stats");
  EXPECT_NE(text.find("| c3-expert | 5 | 25 of 25 (5 5 5 5 5) | 1.00 | 1.00-1.00 | 0 of 25"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| c3-expert vs ev1-expert | +5.00 | 0.0079 | 0.0079 | differs |"),
            std::string::npos)
      << text;
  // The control scores nothing, but there is no blind-trained cell: the claim is not made.
  EXPECT_NE(text.find("blind-trained not measured, sighted C3 interval's lower end 1.00: not "
                      "measured"),
            std::string::npos)
      << text;
  // A blind-trained cell (no control tests) that scores nothing: both controls are below the
  // sighted cell's interval, so the claim stands.
  for (int t = 0; t < 5; ++t) {
    const fs::path trial = out / "c3-blind-expert" / "C3_expert" / ("trial_" + std::to_string(t));
    fs::create_directories(trial);
    std::ofstream(trial / "done") << "wall_s 1\n";
    std::ofstream csv(trial / "tests.csv");
    csv << "after_episode,final,env_seed,steps,score,features_zeroed,label_error\n";
    for (int k = 0; k < 5; ++k) csv << "30,1," << k << ",100,0,0,0.1\n";
  }
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(out.string() + ".stats");
  const std::string with_blind = read_text(out.string() + ".stats");
  EXPECT_NE(
      with_blind.find("| c3-blind-expert | 5 | 0 of 25 (0 0 0 0 0) | 0.00 | 0.00-0.00 | - | - |"),
      std::string::npos)
      << with_blind;
  EXPECT_NE(with_blind.find("other-seed control 0.00, blind-trained 0.00, sighted C3 interval's "
                            "lower end 1.00: stands"),
            std::string::npos)
      << with_blind;
  fs::remove_all(out);
  fs::remove(out.string() + ".stats");
}

// The second registration: its own seed, the balls around the robot, 5 trials, three cells; a
// run that was never registered is refused.
TEST(ConfirmatoryScoop, TheSecondRunHasItsOwnSeedLayoutAndCells) {
  const fs::path out = fs::temp_directory_path() / "cubedagger_confirmatory_run2_test";
  const std::string script = std::string(CUBEDAGGER_TEST_DIR) +
                             "/../../scripts/confirmatory-scoop.sh --exe " + CUBEDAGGER_CLI_EXE +
                             " --person-exe " + CUBEDAGGER_PERSON_EXE + " --out " + out.string();
  const std::string printed = out.string() + ".txt";
  ASSERT_EQ(std::system((script + " --run 2 --dry-run > " + printed + " 2>&1").c_str()), 0);
  const std::string text = read_text(printed);
  for (const char* cell : {"/c3-expert ", "/ev1-expert ", "/c3-blind-expert "})
    EXPECT_NE(text.find(cell), std::string::npos) << text;
  EXPECT_EQ(text.find("--teachers person"), std::string::npos) << text;
  for (const char* option :
       {"--balls around --trials 5", "--seed 61809274", "--control-features other-seed"})
    EXPECT_NE(text.find(option), std::string::npos) << option << "\n" << text;
  const int refused = std::system((script + " --run 3 --dry-run > " + printed + " 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(refused) && WEXITSTATUS(refused) == 2) << refused;
  EXPECT_NE(read_text(printed).find("--run takes 1 or 2, not '3'"), std::string::npos)
      << read_text(printed);
  fs::remove(printed);
  fs::remove_all(out);
}

}  // namespace
