#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "cubedagger/scoop/scoop_robot.hpp"

using cubedagger::Vec;
using cubedagger::VecF;
using namespace cubedagger::scoop;

namespace {

std::string model_path() { return std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml"; }

ScoopRobot make_robot() {
  ScoopConfig c;
  c.model_path = model_path();
  return ScoopRobot(c);
}

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace

TEST(ScoopRobot, HasThePaperSizes) {
  ScoopRobot r = make_robot();
  EXPECT_EQ(r.name(), "scoop");
  EXPECT_EQ(r.action_dim(), 6);
  EXPECT_EQ(r.observation_dim(), 6);
  EXPECT_EQ(r.episode_steps(), 1800);
  EXPECT_DOUBLE_EQ(r.control_period_s(), 1.0 / 30.0);
}

// Whether a point lies inside the view of the onboard camera with the torso at home (scoop.xml:
// the camera at (0.215, 0, 0.04) on the torso, which stands at (0, 0, 0.4), pitched 40 degrees
// down, vertical field of view 75 degrees, 4:3).
bool in_home_camera_view(const Eigen::Vector3d& point) {
  const double pitch = 40 * M_PI / 180, half_v = 37.5 * M_PI / 180;
  const double half_h = std::atan(std::tan(half_v) * 4.0 / 3.0);
  const Eigen::Vector3d rel = point - Eigen::Vector3d(0.215, 0, 0.44);
  const double depth = rel.x() * std::cos(pitch) - rel.z() * std::sin(pitch);
  const double up = rel.x() * std::sin(pitch) + rel.z() * std::cos(pitch);
  return depth > 0 && std::abs(rel.y()) / depth < std::tan(half_h) &&
         std::abs(up) / depth < std::tan(half_v);
}

TEST(ScoopRobot, InViewLayoutPutsTheBallsInFrontOfTheRobot) {
  ScoopConfig cfg;
  cfg.balls = ball_layout_from_string("in-view");
  EXPECT_STREQ(to_string(cfg.balls), "in-view");
  EXPECT_THROW(ball_layout_from_string("behind"), std::invalid_argument);
  ScoopRobot r(cfg);
  VecF obs;
  const double slots[3][2] = {{0.85, 0.0}, {0.65, -0.4}, {0.65, 0.4}};
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    r.reset(seed, obs);
    const auto p = r.privileged();
    for (int i = 0; i < kBalls; ++i) {
      EXPECT_NEAR(p.ball_position[i].x(), slots[i][0], 0.1 + 1e-9) << ball_name(i);
      EXPECT_NEAR(p.ball_position[i].y(), slots[i][1], 0.1 + 1e-9) << ball_name(i);
      EXPECT_TRUE(in_home_camera_view(p.ball_position[i])) << ball_name(i) << " seed " << seed;
    }
  }
  // Around the robot, the default, the camera sees only the front ball from the home pose.
  ScoopRobot around{ScoopConfig{}};
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    around.reset(seed, obs);
    const auto p = around.privileged();
    EXPECT_TRUE(in_home_camera_view(p.ball_position[0])) << "seed " << seed;
    EXPECT_FALSE(in_home_camera_view(p.ball_position[1])) << "seed " << seed;
    EXPECT_FALSE(in_home_camera_view(p.ball_position[2])) << "seed " << seed;
  }
}

TEST(ScoopRobot, CopiedStateStepsAsTheOriginal) {
  ScoopRobot a = make_robot(), b = make_robot();
  VecF oa, ob;
  a.reset(4, oa);
  b.reset(9, ob);
  Vec act(6);
  act << 0.3, -0.2, -0.5, 0, 0.1, 0.4;
  for (int t = 0; t < 20; ++t) a.step(act, oa);
  b.copy_state_from(a);
  EXPECT_EQ(b.step_index(), a.step_index());
  EXPECT_EQ(b.target(), a.target());
  for (int t = 0; t < 20; ++t) {
    a.step(act, oa);
    b.step(act, ob);
  }
  EXPECT_EQ(oa, ob);
  EXPECT_EQ(a.torso_pose(), b.torso_pose());
  for (int i = 0; i < kBalls; ++i)
    EXPECT_EQ(a.privileged().ball_position[i], b.privileged().ball_position[i]);
  EXPECT_EQ(a.score(), b.score());
}

TEST(ScoopRobot, ResetPlacesThreeBallsFromTheSeed) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(7, obs);
  const auto a = r.privileged();
  r.reset(7, obs);
  const auto b = r.privileged();
  r.reset(8, obs);
  const auto c = r.privileged();
  const double slots[3][2] = {{0.85, 0.0}, {0.3, -0.65}, {0.3, 0.65}};
  for (int i = 0; i < kBalls; ++i) {
    EXPECT_EQ(a.ball_position[i], b.ball_position[i]);
    EXPECT_NE(a.ball_position[i], c.ball_position[i]);
    EXPECT_NEAR(a.ball_position[i].x(), slots[i][0], 0.1 + 1e-9) << ball_name(i);
    EXPECT_NEAR(a.ball_position[i].y(), slots[i][1], 0.1 + 1e-9) << ball_name(i);
    EXPECT_NEAR(a.ball_position[i].z(), 0.035, 1e-9);
    EXPECT_FALSE(a.scooped[i]);
    EXPECT_FALSE(a.in_net[i]);
  }
  EXPECT_EQ(r.score(), 0);
  EXPECT_EQ(obs.size(), 6);
  EXPECT_EQ(r.step_index(), 0);
}

TEST(ScoopRobot, ActionsMapToThePoseBoundsAndAreClipped) {
  ScoopRobot r = make_robot();
  const Vec lo = r.to_physical(Vec::Constant(6, -1.0));
  const Vec hi = r.to_physical(Vec::Constant(6, 5.0));  // clipped to +1
  const double expect_lo[6] = {-0.6, -1.2, 0.235, -0.3, -0.35, -2.0};
  const double expect_hi[6] = {1.4, 1.2, 0.55, 0.3, 0.35, 2.0};
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(lo[i], expect_lo[i]);
    EXPECT_DOUBLE_EQ(hi[i], expect_hi[i]);
  }
  const Vec mid(Vec::Zero(6));
  EXPECT_TRUE(r.to_normalised(r.to_physical(mid)).isApprox(mid, 1e-12) ||
              r.to_normalised(r.to_physical(mid)).norm() < 1e-12);
  // Driving to the extreme corner keeps the torso inside the bounds.
  VecF obs;
  r.reset(0, obs);
  for (int t = 0; t < 120; ++t) r.step(Vec::Constant(6, 3.0), obs);
  const Vec pose = r.torso_pose();
  for (int i = 0; i < 6; ++i) {
    EXPECT_LE(pose[i], expect_hi[i] + 0.01) << i;
    EXPECT_NEAR(pose[i], expect_hi[i], 0.03) << i;
  }
  EXPECT_TRUE(obs.isApprox(VecF::Ones(6)));  // the observation is the (clipped) target
}

TEST(ScoopRobot, RateActionsMoveTheTargetByUpToTheSpeedLimitsAndHoldStopsWhereItIs) {
  ScoopConfig c;
  c.model_path = model_path();
  c.action = ScoopActionMode::kRate;
  ScoopRobot r(c);
  EXPECT_FALSE(r.action_is_target());
  // x moves at most 0.6 m/s over half a range of 1 m per 1/30 s; z 0.6 m/s over 0.1575 m.
  EXPECT_NEAR(r.rate_step()[0], 0.6 / 30.0 / 1.0, 1e-12);
  EXPECT_NEAR(r.rate_step()[2], 0.6 / 30.0 / (0.5 * (0.55 - 0.235)), 1e-9);
  VecF obs;
  r.reset(0, obs);
  const Vec home = r.to_normalised(r.target());
  Vec a = Vec::Zero(6);
  r.step(a, obs);
  EXPECT_LT((r.to_normalised(r.target()) - home).cwiseAbs().maxCoeff(), 1e-12) << "0 holds";
  a << 1, -0.5, 0, 0, 0, 2;  // beyond 1 is clipped to the speed limit
  r.step(a, obs);
  const Vec t = r.to_normalised(r.target());
  EXPECT_NEAR(t[0] - home[0], r.rate_step()[0], 1e-12);
  EXPECT_NEAR(t[1] - home[1], -0.5 * r.rate_step()[1], 1e-12);
  EXPECT_NEAR(t[5] - home[5], r.rate_step()[5], 1e-12);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(obs[i], float(t[i]), 1e-6) << "the state is the target";
  // At a bound the target stays inside it.
  a << 1, 0, 0, 0, 0, 0;
  for (int s = 0; s < 200; ++s) r.step(a, obs);
  EXPECT_NEAR(r.to_normalised(r.target())[0], 1.0, 1e-12);
  // Holding: the rate that moves the target onto the measured pose, so the robot stops there.
  a << -1, 0, 0, 0, 0, 0;
  for (int s = 0; s < 10; ++s) r.step(a, obs);  // moving back at full speed
  Vec hold;
  for (int s = 0; s < 60; ++s) {
    r.hold_action(hold);
    ASSERT_LE(hold.cwiseAbs().maxCoeff(), 1.0);
    r.step(hold, obs);
  }
  const Vec here = r.to_normalised(r.torso_pose());
  EXPECT_LT(std::abs(here[0] - r.to_normalised(r.target())[0]), 0.01);
  const double x_stopped = here[0];
  for (int s = 0; s < 30; ++s) {
    r.hold_action(hold);
    r.step(hold, obs);
  }
  EXPECT_NEAR(r.to_normalised(r.torso_pose())[0], x_stopped, 0.005) << "held still";
}

// The speed limits are per second: a robot that takes an action every period (a real robot over
// the link at the loop's rate) moves its target by the limits times that period, so that its
// speed does not depend on the rate. The simulated robot's own step is the 1/30 s one.
TEST(ScoopRobot, RateStepsFollowThePeriodAtTheSameSpeedLimits) {
  ScoopConfig c;
  c.model_path = model_path();
  c.action = ScoopActionMode::kRate;
  const ScoopRobot r(c);
  const Vec per_s = r.max_rate_per_s();
  EXPECT_NEAR(per_s[0], 0.6 / 1.0, 1e-12);  // x: 0.6 m/s over a half-range of 1 m
  for (int i = 0; i < kPoseDim; ++i) {
    EXPECT_NEAR(r.rate_step_for(1.0 / 30.0)[i], r.rate_step()[i], 1e-15);
    EXPECT_NEAR(r.rate_step_for(1.0 / 60.0)[i], 0.5 * r.rate_step()[i], 1e-15);
    // Per second the same at 30, 60 and 500 Hz.
    EXPECT_NEAR(60 * r.rate_step_for(1.0 / 60.0)[i], 30 * r.rate_step()[i], 1e-12);
    EXPECT_NEAR(500 * r.rate_step_for(1.0 / 500.0)[i], per_s[i], 1e-12);
  }
  EXPECT_THROW(r.rate_step_for(0), std::invalid_argument);
}

TEST(ScoopRobot, TheLowestPosePutsTheNetOnTheFloor) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(0, obs);
  Vec a = r.to_normalised(r.torso_pose());
  a[2] = -1.0;
  for (int t = 0; t < 60; ++t) r.step(a, obs);
  // The torso reaches its lowest pose, 0.235 m; the net, whose floor hangs 0.264 m under the
  // torso origin, rides up its slide by the difference and rests within a few mm of the ground.
  EXPECT_NEAR(r.torso_pose()[2], 0.235, 0.004);
  EXPECT_NEAR(r.torso_pose()[2] - 0.264 + r.net_lift(), 0.0, 0.004);
  // At 0.265 m the net sits on its lower stop with its floor just above the ground.
  a[2] = r.to_normalised(Vec((Vec(6) << 0, 0, 0.265, 0, 0, 0).finished()))[2];
  for (int t = 0; t < 60; ++t) r.step(a, obs);
  EXPECT_NEAR(r.torso_pose()[2], 0.265, 0.004);
  EXPECT_LT(r.net_lift(), 0.004);
  // In the air it hangs on its stop.
  a[2] = 1.0;
  for (int t = 0; t < 60; ++t) r.step(a, obs);
  EXPECT_LT(r.net_lift(), 1e-3);
}

TEST(ScoopRobot, InternalControllerSmoothsAtNinetyHertz) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(0, obs);
  const Vec home = r.torso_pose();
  Vec target = home;
  target[0] += 1.0;  // a 1 m jump of the target
  r.step(r.to_normalised(target), obs);
  EXPECT_EQ(r.controller_ticks(), 3);
  EXPECT_EQ(r.physics_steps(), 15);
  // Rate limit 0.6 m/s: three ticks of 1/90 s move the setpoint 0.02 m, not 1 m.
  EXPECT_NEAR(r.setpoint()[0] - home[0], 3 * 0.6 / 90.0, 1e-9);
  EXPECT_LT(r.torso_pose()[0] - home[0], 0.03);
  EXPECT_DOUBLE_EQ(r.target()[0], target[0]);
  // It arrives later without overshoot worth the name.
  double max_x = -1;
  for (int t = 0; t < 90; ++t) {
    r.step(r.to_normalised(target), obs);
    max_x = std::max(max_x, r.torso_pose()[0]);
  }
  EXPECT_NEAR(r.torso_pose()[0], target[0], 0.01);
  EXPECT_LT(max_x, target[0] + 0.02);
  EXPECT_EQ(r.controller_ticks(), 91 * 3);
}

TEST(ScoopRobot, ScoreCountsABallHeldLiftedInTheNet) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(0, obs);
  Vec lifted(6);
  lifted << 0.0, 0.0, 0.45, 0.0, -0.2, 0.0;  // net up, nose up
  r.set_torso_pose(lifted);
  // Drop the front ball into the net: net frame (0.1, 0, -0.22) -> world.
  const double c = std::cos(-0.2), s = std::sin(-0.2);
  const Eigen::Vector3d p_net(0.1, 0.0, -0.22);
  const Eigen::Vector3d p_world(c * p_net.x() + s * p_net.z(), 0.0,
                                0.45 - s * p_net.x() + c * p_net.z());
  r.place_ball(0, p_world);
  EXPECT_TRUE(r.privileged().in_net[0]);
  const Vec hold = r.to_normalised(lifted);
  double reward = 0;
  int counted_at = -1;
  for (int t = 0; t < 30; ++t) {
    reward += r.step(hold, obs).reward;
    if (counted_at < 0 && r.score() == 1) counted_at = t;
  }
  EXPECT_EQ(r.score(), 1);
  EXPECT_DOUBLE_EQ(reward, 1.0);  // counted once, then latched
  EXPECT_EQ(counted_at, 9);       // after hold_steps = 10 steps in the net and lifted
  EXPECT_TRUE(r.privileged().scooped[0]);
  EXPECT_FALSE(r.privileged().scooped[1]);
}

TEST(ScoopRobot, ABallOnTheFloorUnderTheNetDoesNotCount) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(0, obs);
  Vec high(6);
  high << 0.0, 0.0, 0.40, 0.0, 0.0, 0.0;
  r.set_torso_pose(high);
  r.place_ball(0, Eigen::Vector3d(0.15, 0.0, 0.035));  // under the net, not in it
  for (int t = 0; t < 30; ++t) r.step(r.to_normalised(high), obs);
  EXPECT_EQ(r.score(), 0);
}

TEST(ScoopRobot, RefusesBadActions) {
  ScoopRobot r = make_robot();
  VecF obs;
  r.reset(0, obs);
  EXPECT_THROW(r.step(Vec::Zero(5), obs), std::invalid_argument);
  Vec nan = Vec::Zero(6);
  nan[2] = std::nan("");
  EXPECT_THROW(r.step(nan, obs), std::invalid_argument);
}

TEST(ScoopRobot, RefusesMissingAndMismatchedModels) {
  ScoopConfig c;
  c.model_path = "/nonexistent/scoop.xml";
  try {
    ScoopRobot r(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scoop.xml"), std::string::npos) << e.what();
  }
  c.model_path = write_temp("cubedagger_scoop_garbage.xml", "<mujoco><worldbody><oops/></mujoco>");
  EXPECT_THROW(ScoopRobot{c}, std::runtime_error);
  c.model_path = write_temp("cubedagger_scoop_pendulum.xml", R"(<mujoco>
  <compiler autolimits="true"/>
  <option timestep="0.0022222222222222222"/>
  <worldbody><body name="torso"><joint name="torso_x" type="slide" range="0 1"/>
  <geom type="sphere" size="0.1"/></body></worldbody></mujoco>)");
  try {
    ScoopRobot r(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("missing actuator 'torso_x'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("fix"), std::string::npos) << msg;
  }
}
