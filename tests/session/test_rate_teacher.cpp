// Rate control of a pose target: the deflection moves the target, a released device holds it,
// and a simulated operator closes the loop on the expert's target.

#include <gtest/gtest.h>

#include <atomic>

#include "cubedagger/session/teacher.hpp"
#include "cubedagger/teachers/simulated_human.hpp"
#include "tracking_task.hpp"

using namespace cubedagger;
using namespace cubedagger::session;

namespace {

class StickDevice final : public devices::InputDevice {
 public:
  std::string name() const override { return "stick"; }
  void start() override {}
  void stop() override {}
  devices::InputState latest() const override {
    devices::InputState s;
    s.connected = connected;
    s.deadman_ok = deadman;
    s.axes[0] = x;
    return s;
  }
  devices::DeviceStatus status() const override { return {devices::Health::kOk, "stick"}; }
  double x = 0;
  bool connected = true, deadman = true;
};

Vec vec1(double v) {
  Vec a(1);
  a[0] = v;
  return a;
}

}  // namespace

TEST(RateTeacher, DeflectionMovesTheTargetAndReleaseHoldsIt) {
  auto stick = std::make_shared<StickDevice>();
  RateControl rc;
  rc.speed = {0.6};
  rc.period_s = 0.05;
  RateTeacher t(stick, AxisMap::identity(1), rc);
  VecF obs(3);
  Vec a(1);
  bool gate = false;
  EXPECT_FALSE(t.act(obs, a, gate));   // no starting pose yet: no action
  t.observe_command(vec1(0.2), true);  // the episode starts with the robot at 0.2
  stick->x = 1.0;
  ASSERT_TRUE(t.act(obs, a, gate));
  EXPECT_NEAR(a[0], 0.2 + 0.6 * 0.05, 1e-12);
  for (int i = 0; i < 100; ++i) t.act(obs, a, gate);
  EXPECT_DOUBLE_EQ(a[0], 1.0);  // within the bounds
  stick->x = 0.0;               // released: the target holds
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(t.act(obs, a, gate));
  EXPECT_DOUBLE_EQ(a[0], 1.0);
  stick->x = -0.5;
  t.act(obs, a, gate);
  EXPECT_NEAR(a[0], 1.0 - 0.5 * 0.6 * 0.05, 1e-12);
  // Its own target ignores what the robot was sent, until a hold restarts it there.
  t.observe_command(vec1(-0.3), false);
  stick->x = 0.0;
  t.act(obs, a, gate);
  EXPECT_NEAR(a[0], 1.0 - 0.5 * 0.6 * 0.05, 1e-12);
  t.observe_command(vec1(-0.3), true);
  t.act(obs, a, gate);
  EXPECT_DOUBLE_EQ(a[0], -0.3);
  // No action without the device or its deadman.
  stick->deadman = false;
  EXPECT_FALSE(t.act(obs, a, gate));
  stick->deadman = true;
  stick->connected = false;
  EXPECT_FALSE(t.act(obs, a, gate));
  EXPECT_THROW(RateTeacher(stick, AxisMap::identity(1), RateControl{{-1.0}}),
               std::invalid_argument);
  EXPECT_EQ(rate_origin_from_string("executed"), RateOrigin::kExecuted);
  EXPECT_THROW(rate_origin_from_string("both"), std::invalid_argument);
}

// With rate actions the deflection is the action: the SpaceMouse settings' speed (units per
// second) scales it against the robot's speed limit, so that a full deflection commands that
// speed (it was ignored: a full deflection always commanded the limit).
TEST(DeviceTeacher, TheRateSpeedScalesTheDeflectionAgainstTheSpeedLimit) {
  auto stick = std::make_shared<StickDevice>();
  stick->x = 1.0;
  // The limit: 2 units/s; the speed asked: 0.5 units/s, then 10 (more than the robot can).
  DeviceTeacher slow(stick, AxisMap::rate_speed({0.5}, {2.0}));
  Vec a(1);
  bool gate = false;
  ASSERT_TRUE(slow.act(VecF::Zero(3), a, gate));
  EXPECT_DOUBLE_EQ(a[0], 0.25);
  DeviceTeacher fast(stick, AxisMap::rate_speed({10.0}, {2.0}));
  ASSERT_TRUE(fast.act(VecF::Zero(3), a, gate));
  EXPECT_DOUBLE_EQ(a[0], 1.0);  // never past the limit
  stick->x = -0.5;
  ASSERT_TRUE(slow.act(VecF::Zero(3), a, gate));
  EXPECT_DOUBLE_EQ(a[0], -0.125);
  EXPECT_THROW(AxisMap::rate_speed({0.5, 0.5}, {2.0}), std::invalid_argument);
  EXPECT_THROW(AxisMap::rate_speed({0.5}, {0.0}), std::invalid_argument);
  EXPECT_THROW(AxisMap::rate_speed({-1.0}, {2.0}), std::invalid_argument);
  // Its presence is the device's: connected, with the deadman held.
  EXPECT_TRUE(slow.present());
  stick->deadman = false;
  EXPECT_FALSE(slow.present());
}

TEST(RateTeacher, FromTheExecutedActionItFollowsWhatTheRobotWasSent) {
  auto stick = std::make_shared<StickDevice>();
  RateControl rc;
  rc.speed = {1.0};
  rc.period_s = 0.1;
  rc.origin = RateOrigin::kExecuted;
  RateTeacher t(stick, AxisMap::identity(1), rc);
  VecF obs(3);
  Vec a(1);
  bool gate = false;
  t.observe_command(vec1(0.0), true);
  t.observe_command(vec1(0.5), false);  // the agent moved the robot
  stick->x = 0.0;                       // a passive teacher labels the agent's own motion
  ASSERT_TRUE(t.act(obs, a, gate));
  EXPECT_DOUBLE_EQ(a[0], 0.5);
  stick->x = 1.0;
  t.act(obs, a, gate);
  EXPECT_DOUBLE_EQ(a[0], 0.6);
}

TEST(SimulatedOperator, DeflectsTowardTheExpertTargetAfterItsReactionDelay) {
  teachers::SimulatedOperatorOptions o;
  o.reaction_delay_ms = 100;
  o.control_period_s = 0.05;  // 2 ticks of delay
  o.noise_std = 0;
  o.gain = 4;
  auto op =
      std::make_shared<teachers::SimulatedOperator>(std::make_shared<test::PoseExpert>(), 1, o);
  op->start();
  VecF obs(3);
  obs << 0.f, 0.6f, 0.f;
  op->observe(obs, vec1(0.0));  // gap 0.6: full deflection, visible 2 ticks later
  EXPECT_EQ(op->latest().axes[0], 0.0);
  op->observe(obs, vec1(0.5));  // gap 0.1: 0.4
  EXPECT_EQ(op->latest().axes[0], 0.0);
  op->observe(obs, vec1(0.6));
  EXPECT_DOUBLE_EQ(op->latest().axes[0], 1.0);
  op->observe(obs, vec1(0.6));
  EXPECT_NEAR(op->latest().axes[0], 0.4, 1e-12);
  op->observe(obs, vec1(0.6));
  EXPECT_EQ(op->latest().axes[0], 0.0);  // on target: released
  EXPECT_DOUBLE_EQ(op->intent()[0], 0.6);
  EXPECT_THROW(teachers::SimulatedOperator(nullptr, 1, o), std::invalid_argument);
  EXPECT_THROW(teachers::SimulatedOperator(std::make_shared<test::PoseExpert>(), 7, o),
               std::invalid_argument);
}

TEST(SimulatedOperator, DrivesARateTeacherOntoTheExpertTarget) {
  teachers::SimulatedOperatorOptions o;
  o.control_period_s = 0.05;
  o.seed = 4;
  auto op =
      std::make_shared<teachers::SimulatedOperator>(std::make_shared<test::PoseExpert>(), 1, o);
  RateControl rc;
  rc.speed = {0.5};
  rc.period_s = 0.05;
  RateTeacher t(op, AxisMap::identity(1), rc);
  t.set_before_act([&](const VecF& obs, const Vec& target) { op->observe(obs, target); });
  t.start();
  t.observe_command(vec1(-0.4), true);
  VecF obs(3);
  obs << 0.f, 0.6f, 0.f;
  Vec a(1);
  bool gate = false;
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(t.act(obs, a, gate));  // 10 s
  EXPECT_NEAR(a[0], 0.6, 0.05);
}
