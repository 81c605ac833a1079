// cubedagger-scoop-probe's bad input: each is refused before anything is rendered, with a
// message naming the accepted values.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

namespace {

struct Result {
  int status = -1;
  std::string output;
};

Result run_probe(const std::string& args) {
  const std::string cmd = std::string(CUBEDAGGER_PROBE_EXE) + " " + args + " 2>&1";
  Result r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), int(buf.size()), p) != nullptr) r.output += buf.data();
  const int w = ::pclose(p);
  r.status = WIFEXITED(w) ? WEXITSTATUS(w) : -1;
  return r;
}

TEST(ScoopProbe, AnUnknownBallLayoutIsNamedWithTheAcceptedOnes) {
  const Result r = run_probe("--balls nowhere --episodes 2 --steps 1");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("unknown ball layout 'nowhere': use around or in-view"),
            std::string::npos)
      << r.output;
}

TEST(ScoopProbe, TooFewEpisodesPrintsTheUsage) {
  const Result r = run_probe("--episodes 1");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("usage: cubedagger-scoop-probe"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("[--balls around|in-view]"), std::string::npos) << r.output;
}

TEST(ScoopProbe, AsManyHeldOutEpisodesAsEpisodesPrintsTheUsage) {
  const Result r = run_probe("--episodes 4 --held-out 4");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("[--held-out N>=1]"), std::string::npos) << r.output;
}

TEST(ScoopProbe, AMissingEncoderFileIsNamed) {
  const Result r = run_probe("--encoder /nonexistent/encoder.onnx --episodes 2 --steps 1");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/encoder.onnx"), std::string::npos) << r.output;
}

}  // namespace
