// The session sub-commands of the `cubedagger` tool, run as a user would run them.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/recorder.hpp"
#include "cubedagger/record/session_config.hpp"
#include "record_test_util.hpp"

namespace cubedagger::record {
namespace {

using test::TempDir;

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

Result cli(const std::string& arguments) {
  const char* exe = std::getenv("CUBEDAGGER_CLI");
  Result r;
  if (!exe) {
    r.output = "CUBEDAGGER_CLI is not set (tests/record/CMakeLists.txt sets it)";
    return r;
  }
  FILE* p = ::popen((std::string(exe) + " " + arguments + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Two recorded teaching episodes of the real engine on a synthetic task.
void record_session(const std::string& path) {
  EngineConfig c;
  c.policy = PolicyConfig::simulation(3, 2);
  c.policy.heads = 4;
  c.policy.hidden = {8};
  c.method = MethodConfig::by_name("C3");
  c.batch_size = 10;
  Engine engine(c);
  RecorderConfig rc = test::recorder_config(4, 2, 3);
  Recorder rec(path, rc);
  for (int e = 0; e < 2; ++e) {
    engine.begin_episode();
    rec.begin_episode(episode_info(e, "synthetic", c));
    for (int t = 0; t < 30; ++t) {
      const float s[3] = {float(std::sin(0.2 * t)), float(std::cos(0.3 * t)), 1.0f};
      const double a[2] = {0.5 * s[0], -0.25 * s[1]};
      rec.push(engine.step(s, a), 1.0);
    }
    engine.end_episode();
    rec.end_episode(e, "truncated", 30.0);
  }
  ASSERT_TRUE(rec.close());
}

TEST(SessionCli, InspectReplayExportImport) {
  TempDir dir;
  const std::string session = dir.file("s.cdsession");
  record_session(session);

  Result r = cli("inspect " + session);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 episodes, 60 steps"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("C3 (2)"), std::string::npos) << r.output;

  r = cli("inspect --check " + session);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("check: ok"), std::string::npos) << r.output;

  r = cli("replay " + session + " --episode 1");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("episode 1 (C3, rule consensus): 30 steps, 0 mismatches"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("replay reproduces"), std::string::npos) << r.output;

  r = cli("replay " + session + " --all");
  EXPECT_EQ(r.code, 0) << r.output;

  r = cli("export " + session + " " + dir.file("s.hdf5"));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 demos, 60 samples"), std::string::npos) << r.output;

  r = cli("import " + dir.file("s.hdf5") + " " + dir.file("back.cdsession"));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 episodes, 60 samples, state 3, actions 2"), std::string::npos)
      << r.output;

  r = cli("inspect " + dir.file("back.cdsession"));
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("imported (2)"), std::string::npos) << r.output;

  // An imported session has no candidates to replay.
  r = cli("replay " + dir.file("back.cdsession") + " --episode 0");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no agent candidates"), std::string::npos) << r.output;
}

TEST(SessionCli, MistakesGiveClearMessagesAndExitCodes) {
  TempDir dir;
  const std::string session = dir.file("s.cdsession");
  record_session(session);
  {
    std::ofstream f(dir.file("notes.txt"));
    f << "not a session";
  }
  Result r = cli("inspect " + dir.file("notes.txt"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("not a CubeDAgger session file"), std::string::npos) << r.output;

  r = cli("inspect " + dir.file("missing.cdsession"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;

  r = cli("replay " + session);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--episode N or --all"), std::string::npos) << r.output;

  r = cli("replay " + session + " --episode 7");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no episode 7"), std::string::npos) << r.output;

  r = cli("import " + dir.file("notes.txt") + " " + dir.file("x.cdsession"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("not an HDF5 file"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.cdsession")));

  r = cli("export " + session);
  EXPECT_EQ(r.code, 2) << r.output;
}

}  // namespace
}  // namespace cubedagger::record
