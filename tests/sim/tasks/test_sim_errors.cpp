// Bad models and physics failures become exceptions with a message a person can act on; MuJoCo
// never gets to exit the process.

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "cubedagger/sim/linear_policy.hpp"
#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {
namespace {

namespace fs = std::filesystem;

/// Writes `xml` into a file of its own under the temporary directory, removed at scope exit.
class TempModel {
 public:
  TempModel(const std::string& stem, const std::string& xml)
      : path_(fs::temp_directory_path() /
              ("cubedagger_sim_" + std::to_string(::getpid()) + "_" + stem + ".xml")) {
    std::ofstream(path_) << xml;
  }
  ~TempModel() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

/// The pendulum model with a chosen actuator block, gear and extra option attributes.
std::string pendulum_xml(
    const std::string& actuators =
        R"(<motor name="torque" joint="hinge" ctrllimited="true" ctrlrange="-1 1"/>)",
    const std::string& body_name = "pole") {
  return R"(<mujoco model="pendulum">
  <option timestep="0.01"/>
  <worldbody>
    <body name=")" +
         body_name + R"(" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.03" mass="0.5"/>
    </body>
  </worldbody>
  <actuator>)" +
         actuators + R"(</actuator>
</mujoco>)";
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(SimErrors, UnknownTaskNamesTheKnownOnes) {
  try {
    make_task("walker");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("walker"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("pendulum"), std::string::npos);
  }
  EXPECT_THROW(make_expert("walker"), std::invalid_argument);
}

TEST(SimErrors, MissingModelFile) {
  const std::string path = "/nonexistent/dir/pendulum.xml";
  const std::string msg = message_of([&] { make_task("pendulum", path); });
  ASSERT_FALSE(msg.empty());
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_NE(msg.find("CUBEDAGGER_RESOURCE_DIR"), std::string::npos) << msg;
}

TEST(SimErrors, MalformedModelFile) {
  TempModel bad("malformed",
                "<mujoco model=\"pendulum\"><worldbody><body name=\"pole\">"
                "<geom type=\"sphere\" size=\"0.1\"/></body></worldbody");
  const std::string msg = message_of([&] { make_task("pendulum", bad.path()); });
  ASSERT_FALSE(msg.empty());
  EXPECT_NE(msg.find(bad.path()), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Fix:"), std::string::npos) << msg;
}

TEST(SimErrors, ModelWithTheWrongSizes) {
  TempModel two("two_actuators",
                pendulum_xml(R"(<motor joint="hinge" ctrllimited="true" ctrlrange="-1 1"/>
                      <motor joint="hinge" ctrllimited="true" ctrlrange="-1 1"/>)"));
  std::string msg = message_of([&] { make_task("pendulum", two.path()); });
  EXPECT_NE(msg.find("nu (actuators) = 1, found 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("pendulum.xml"), std::string::npos) << msg;

  TempModel renamed(
      "renamed_body",
      pendulum_xml(R"(<motor joint="hinge" ctrllimited="true" ctrlrange="-1 1"/>)", "stick"));
  msg = message_of([&] { make_task("pendulum", renamed.path()); });
  EXPECT_NE(msg.find("missing body 'pole'"), std::string::npos) << msg;

  TempModel unlimited("unlimited", pendulum_xml(R"(<motor joint="hinge"/>)"));
  msg = message_of([&] { make_task("pendulum", unlimited.path()); });
  EXPECT_NE(msg.find("no ctrlrange"), std::string::npos) << msg;
}

TEST(SimErrors, WrongActionSizeAndNanAction) {
  auto env = make_task("pendulum");
  VecF obs;
  env->reset(0, obs);
  EXPECT_THROW(env->step(Vec::Zero(2), obs), std::invalid_argument);
  Vec nan_action(1);
  nan_action[0] = std::nan("");
  EXPECT_THROW(env->step(nan_action, obs), std::runtime_error);
}

// A MuJoCo error raised inside mj_step (here injected through the control callback, which
// the engine calls mid-step) must surface as an exception naming the task and the step.
TEST(SimErrors, MujocoErrorMidRunIsAnException) {
  auto env = make_task("pendulum");
  VecF obs;
  env->reset(0, obs);
  mjcb_control = [](const mjModel*, mjData* d) {
    if (d->time > 0.525) mju_error("injected engine failure");
  };
  Vec a = Vec::Zero(1);
  std::string msg;
  int steps = 0;
  try {
    for (; steps < 100; ++steps) env->step(a, obs);
  } catch (const std::runtime_error& e) {
    msg = e.what();
  }
  mjcb_control = nullptr;
  ASSERT_FALSE(msg.empty()) << "no exception after " << steps << " steps";
  EXPECT_EQ(steps, 10);  // 0.05 s per step: the 11th step crosses t = 0.525 s
  EXPECT_NE(msg.find("task 'pendulum', step 10"), std::string::npos) << msg;
  EXPECT_NE(msg.find("injected engine failure"), std::string::npos) << msg;
  // The task refuses to continue until it is reset, then works again.
  EXPECT_THROW(env->step(a, obs), std::runtime_error);
  env->reset(1, obs);
  EXPECT_NO_THROW(env->step(a, obs));
}

TEST(SimErrors, NumericalInstabilityIsReported) {
  TempModel wild(
      "unstable",
      pendulum_xml(R"(<motor joint="hinge" gear="1e14" ctrllimited="true" ctrlrange="-1 1"/>)"));
  auto env = make_task("pendulum", wild.path());
  VecF obs;
  env->reset(0, obs);
  const std::string msg = message_of([&] {
    for (int t = 0; t < 50; ++t) env->step(Vec::Ones(1), obs);
  });
  EXPECT_NE(msg.find("task 'pendulum', step 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("qacc"), std::string::npos) << msg;
}

TEST(SimErrors, LinearPolicyFileRoundTripAndErrors) {
  LinearPolicy p;
  p.mean = (Vec(2) << 0.5, -1.0).finished();
  p.stddev = (Vec(2) << 2.0, 0.25).finished();
  p.weights = (Mat(1, 2) << 1.5, -0.5).finished();
  p.bias = (Vec(1) << 0.1).finished();
  TempModel file("policy", "");
  p.save(file.path());
  const LinearPolicy q = LinearPolicy::load(file.path());
  EXPECT_EQ(q.mean, p.mean);
  EXPECT_EQ(q.stddev, p.stddev);
  EXPECT_EQ(q.weights, p.weights);
  EXPECT_EQ(q.bias, p.bias);
  VecF s(2);
  s << 2.5f, -1.25f;  // normalised: (1, -1)
  Vec a;
  q.act(s, a);
  EXPECT_NEAR(a[0], 1.0, 1e-12);  // 1.5 + 0.5 + 0.1 = 2.1, clipped to 1
  s << 0.5f, -1.0f;
  q.act(s, a);
  EXPECT_NEAR(a[0], 0.1, 1e-12);

  std::string msg = message_of([] { LinearPolicy::load("/nonexistent/expert.txt"); });
  EXPECT_NE(msg.find("/nonexistent/expert.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("retrain"), std::string::npos) << msg;
  TempModel wrong_header("bad_header", "hello\n");
  msg = message_of([&] { LinearPolicy::load(wrong_header.path()); });
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;
  TempModel truncated("truncated",
                      "cubedagger-linear-policy 1\nobs_dim 2\naction_dim 1\nmean 0 0\nstd 1\n");
  msg = message_of([&] { LinearPolicy::load(truncated.path()); });
  EXPECT_NE(msg.find("line 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 2 finite numbers after 'std'"), std::string::npos) << msg;
  TempModel bad_std("bad_std",
                    "cubedagger-linear-policy 1\nobs_dim 1\naction_dim 1\nmean 0\nstd 0\n"
                    "w 1\nbias 0\n");
  msg = message_of([&] { LinearPolicy::load(bad_std.path()); });
  EXPECT_NE(msg.find("positive"), std::string::npos) << msg;
  // An expert whose weights do not fit the observation says so.
  LinearExpert expert("test", q);
  VecF wrong(3);
  wrong.setZero();
  EXPECT_THROW(expert.act(wrong, a), std::invalid_argument);
}

TEST(SimErrors, InstalledLayoutIsFoundNextToTheExecutable) {
  const fs::path prefix =
      fs::temp_directory_path() / ("cubedagger_prefix_" + std::to_string(::getpid()));
  fs::create_directories(prefix / "bin");
  EXPECT_EQ(installed_resource_dir((prefix / "bin" / "cubedagger").string()), "");
  fs::create_directories(prefix / "share" / "cubedagger-studio" / "models");
  EXPECT_EQ(installed_resource_dir((prefix / "bin" / "cubedagger").string()),
            (prefix / "share" / "cubedagger-studio").string());
  fs::remove_all(prefix);
}

TEST(SimErrors, ResourceDirFollowsTheEnvironment) {
  ::setenv("CUBEDAGGER_RESOURCE_DIR", "/tmp/cubedagger-no-such-dir", 1);
  EXPECT_EQ(resource_dir(), "/tmp/cubedagger-no-such-dir");
  const std::string msg = message_of([] { make_task("pendulum"); });
  EXPECT_NE(msg.find("/tmp/cubedagger-no-such-dir/models/pendulum.xml"), std::string::npos) << msg;
  const std::string expert_msg = message_of([] { make_expert("halfcheetah-headstand"); });
  EXPECT_NE(expert_msg.find("/tmp/cubedagger-no-such-dir/experts/halfcheetah-headstand.txt"),
            std::string::npos)
      << expert_msg;
  ::unsetenv("CUBEDAGGER_RESOURCE_DIR");
  EXPECT_TRUE(fs::is_regular_file(resource_dir() + "/models/pendulum.xml")) << resource_dir();
}

}  // namespace
}  // namespace cubedagger::sim
