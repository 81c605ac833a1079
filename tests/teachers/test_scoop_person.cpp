// The simulated person (docs/person.md): its delay, its correction of what someone else did, its
// signal-dependent motor noise, its range, a lost percept, and its internal model's prediction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "cubedagger/scoop/scoop_expert.hpp"
#include "cubedagger/teachers/scoop_person.hpp"

using cubedagger::Vec;
using cubedagger::VecF;
using namespace cubedagger::scoop;
using namespace cubedagger::teachers;

namespace {

ScoopConfig config() {
  ScoopConfig c;
  c.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  c.episode_steps = 600;
  c.balls = BallLayout::kInView;
  c.action = ScoopActionMode::kRate;
  return c;
}

// The percepts of an episode driven by the field expert (rate labels): a varied, real motion.
std::vector<Percept> expert_percepts(ScoopRobot& robot, int steps) {
  auto expert = make_scoop_expert(ScoopExpertKind::kField, robot, true);
  VecF obs;
  Vec a;
  robot.reset(3, obs);
  expert->reset();
  std::vector<Percept> out;
  for (int t = 0; t < steps; ++t) {
    out.push_back(percept_of(robot));
    expert->act(obs, a);
    robot.step(a, obs);
  }
  return out;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= double(a.size());
  mb /= double(b.size());
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb);
    aa += (a[i] - ma) * (a[i] - ma);
    bb += (b[i] - mb) * (b[i] - mb);
  }
  return ab / std::sqrt(aa * bb);
}

}  // namespace

TEST(ScoopPerson, AStepInTheRobotsPoseReachesTheDeflectionNoSoonerThanTheDelay) {
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(1, obs);
  PersonOptions o;
  o.seed = 5;
  ScoopPerson a(robot, speed_limits(robot), o), b(robot, speed_limits(robot), o);
  ASSERT_EQ(a.delay_steps(), 6);  // 200 ms at 30 Hz
  const Percept still = percept_of(robot);
  Percept moved = still;
  moved.pose[1] += 0.3;  // 30 cm to the left
  const int k = 40;
  for (int t = 0; t < k; ++t) {
    const Vec ua = a.step(still);
    ASSERT_EQ(ua, b.step(still)) << "step " << t;
  }
  // From step k person a sees the moved robot, person b the still one (the same noise draws).
  for (int t = k; t < k + a.delay_steps(); ++t)
    EXPECT_EQ(Vec(a.step(moved)), Vec(b.step(still)))
        << "the step reached the output early, at " << t;
  const Vec ua = a.step(moved), ub = b.step(still);
  EXPECT_GT((ua - ub).cwiseAbs().maxCoeff(), 1e-6) << "the step never reached the output";
  // Seen as it moved: the estimate has jumped toward the new pose.
  EXPECT_GT(a.estimate().pose[1] - b.estimate().pose[1], 0.1);
}

TEST(ScoopPerson, CorrectsADisplacementThatSomeoneElseCaused) {
  // Two people watch the same robot; for one of them, from step k, someone else (a co-pilot)
  // has moved the robot 20 cm to the left. Both draw the same noise.
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(1, obs);
  PersonOptions o;
  o.seed = 8;
  ScoopPerson moved_one(robot, speed_limits(robot), o), still_one(robot, speed_limits(robot), o);
  const Percept still = percept_of(robot);
  Percept moved = still;
  moved.pose[1] += 0.2;
  const int k = 30, d = moved_one.delay_steps();
  double steer = 0;  // y deflection of the one who saw the displacement, minus the other's
  for (int t = 0; t < k + d + 30; ++t) {
    const Vec a = moved_one.step(t < k ? still : moved);
    const Vec b = still_one.step(still);
    if (t >= k + d) steer += a[1] - b[1];
  }
  // It steered back (toward -y) and its estimate of the present follows where the robot is.
  EXPECT_LT(steer, -1.0);
  EXPECT_NEAR(moved_one.estimate().pose[1] - still_one.estimate().pose[1], 0.2, 0.03);
}

TEST(ScoopPerson, MotorNoiseGrowsWithTheDeflectionAndIsCorrelatedInTime) {
  ScoopRobot robot(config());
  const std::vector<Percept> seen = expert_percepts(robot, 600);
  PersonOptions quiet;
  quiet.seed = 9;
  quiet.motor_noise_ratio = 0;
  // The internal model's filter takes the motor noise's intensity as its process noise, so two
  // persons differing in it would estimate differently; the constant-velocity predictor keeps
  // the estimate and the command equal, and the motor noise is the same for both predictors.
  quiet.predictor = PersonPredictor::kConstantVelocity;
  PersonOptions noisy = quiet;
  noisy.motor_noise_ratio = 0.003;
  PersonOptions instant = noisy;  // no lag: the noise as it is drawn
  instant.neuromuscular_lag_s = 1e-6;
  PersonOptions instant_quiet = instant;
  instant_quiet.motor_noise_ratio = 0;
  ScoopPerson q(robot, speed_limits(robot), quiet), n(robot, speed_limits(robot), noisy);
  ScoopPerson iq(robot, speed_limits(robot), instant_quiet),
      in(robot, speed_limits(robot), instant);
  double small_sq = 0, large_sq = 0;
  int small_n = 0, large_n = 0;
  std::vector<double> d_now, d_before;
  double previous = 0;
  for (std::size_t t = 0; t < seen.size(); ++t) {
    const Vec uq = q.step(seen[t]), un = n.step(seen[t]);
    const Vec uiq = iq.step(seen[t]), uin = in.step(seen[t]);
    ASSERT_EQ(q.commanded(), n.commanded());  // the same percepts and draws: only the noise differs
    for (int i = 0; i < kPoseDim; ++i) {
      const double c = std::abs(in.commanded()[i]);
      const double d = uin[i] - uiq[i];
      if (c == 0) {
        EXPECT_EQ(d, 0.0) << "noise without a command, step " << t;
      }
      if (c > 0 && c < 0.15) small_sq += d * d, ++small_n;
      if (c > 0.4 && c < 0.6) large_sq += d * d, ++large_n;
    }
    const double d = un[0] - uq[0];
    if (t > 20) {
      d_now.push_back(d);
      d_before.push_back(previous);
    }
    previous = d;
  }
  ASSERT_GT(small_n, 30);
  ASSERT_GT(large_n, 30);
  const double small_rms = std::sqrt(small_sq / small_n), large_rms = std::sqrt(large_sq / large_n);
  EXPECT_GT(large_rms, 3 * small_rms) << "small commands " << small_rms << ", large " << large_rms;
  // Through the 0.1 s lag the noise is correlated from step to step (white would give about 0).
  EXPECT_GT(correlation(d_now, d_before), 0.4);
}

TEST(ScoopPerson, TheDeflectionStaysWithinThePucksRange) {
  ScoopRobot robot(config());
  PersonOptions o;
  o.seed = 11;
  o.crossover_rad_s = 500;  // a gain that saturates at once
  o.motor_noise_ratio = 0.5;
  o.observation_noise_ratio = 1.0;
  ScoopPerson p(robot, speed_limits(robot), o);
  const std::vector<Percept> seen = expert_percepts(robot, 300);
  bool saturated = false;
  for (const Percept& s : seen) {
    const Vec& u = p.step(s);
    ASSERT_EQ(u.size(), kPoseDim);
    ASSERT_LE(u.cwiseAbs().maxCoeff(), 1.0);
    saturated = saturated || u.cwiseAbs().maxCoeff() == 1.0;
  }
  EXPECT_TRUE(saturated);
}

TEST(ScoopPerson, ANonFinitePerceptIsALostTeacherAndChangesNothing) {
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(0, obs);
  PersonOptions o;
  o.seed = 3;
  ScoopPerson a(robot, speed_limits(robot), o), b(robot, speed_limits(robot), o);
  const Percept good = percept_of(robot);
  for (int t = 0; t < 10; ++t) a.step(good), b.step(good);
  Percept bad = good;
  bad.pose[5] = std::numeric_limits<double>::quiet_NaN();
  try {
    a.step(bad);
    FAIL() << "a NaN yaw was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("yaw is not finite"), std::string::npos) << e.what();
  }
  Percept lost_ball = good;
  lost_ball.balls[2].x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(a.step(lost_ball), std::runtime_error);
  // Nothing was taken in: the next finite percept gives what it gives without the failures.
  EXPECT_EQ(Vec(a.step(good)), Vec(b.step(good)));
}

TEST(ScoopPerson, RefusesBadOptions) {
  ScoopRobot robot(config());
  PersonOptions o;
  o.delay_ms = -1;
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
  o = {};
  o.neuromuscular_lag_s = 0;
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
  o = {};
  o.crossover_rad_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
  EXPECT_THROW(ScoopPerson(robot, {0.6, 0.6, 0.0, 1.5, 1.5, 1.5}, PersonOptions{}),
               std::invalid_argument);
}

TEST(ScoopPerson, JudgesTheNetFromAPoseAsTheRobotDoes) {
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(2, obs);
  Vec pose(kPoseDim);
  pose << 0.3, -0.2, 0.3, 0.1, -0.2, 0.7;
  robot.set_torso_pose(pose);
  const PrivilegedObservation o = robot.privileged();
  for (int b = 0; b < kBalls; ++b) {
    const Eigen::Vector3d mine =
        ScoopRobot::in_net_frame(o.torso_pose, o.ball_position[std::size_t(b)]);
    EXPECT_LT((mine - o.ball_in_net_frame[std::size_t(b)]).norm(), 1e-9) << ball_name(b);
  }
}

TEST(PersonTeacher, LabelsTheDeflectionWithRateActionsAndItsOwnTargetWithPoseTargets) {
  ScoopConfig c = config();
  ScoopRobot rate_robot(c);
  c.action = ScoopActionMode::kTarget;
  ScoopRobot pose_robot(c);
  PersonOptions o;
  o.seed = 4;
  PersonTeacher rate(rate_robot, o), pose(pose_robot, o);
  VecF obs;
  rate_robot.reset(6, obs);
  pose_robot.reset(6, obs);
  rate.reset();
  pose.reset();
  Vec a, b;
  Vec own = pose_robot.to_normalised(pose_robot.target());
  for (int t = 0; t < 60; ++t) {
    rate.act(obs, a);
    EXPECT_EQ(a, rate.person().deflection());
    pose.act(obs, b);
    own = (own + pose.person().deflection().cwiseProduct(pose_robot.rate_step()))
              .cwiseMax(-1.0)
              .cwiseMin(1.0);
    ASSERT_LT((b - own).cwiseAbs().maxCoeff(), 1e-12) << "step " << t;
    rate_robot.step(a, obs);
    pose_robot.step(b, obs);
  }
  EXPECT_GT(a.cwiseAbs().maxCoeff(), 0.1) << "the person never moved the puck";
}

TEST(ScoopPerson, CorrectsAnAngleErrorBeyondTheOrientationThreshold) {
  // The dead zone of angle errors is the orientation recognition threshold (0.6 deg,
  // docs/person.md): an error between it and the task's old 0.05 rad, the net's pitch that let
  // the lip ride over the floor, is corrected in proportion, a smaller one is let be.
  ScoopRobot robot(config());
  const std::vector<Percept> seen = expert_percepts(robot, 600);
  PersonOptions o;
  o.seed = 12;
  ASSERT_NEAR(o.tolerance_rad, 0.6 * 3.14159265358979 / 180, 1e-4);
  ScoopPerson p(robot, speed_limits(robot), o);
  const double gain = o.crossover_rad_s / speed_limits(robot)[4];
  int corrected = 0, let_be = 0;
  for (const Percept& s : seen) {
    p.step(s);
    const double e = p.goal()[4] - p.estimate().pose[4];
    const double u = p.commanded()[4];
    if (std::abs(e) > o.tolerance_rad && std::abs(e) < 0.05) {
      EXPECT_NEAR(u, std::clamp(gain * (e - std::copysign(o.tolerance_rad, e)), -1.0, 1.0), 1e-12);
      EXPECT_GT(u * e, 0.0) << "an error of " << e << " rad was not corrected toward the goal";
      ++corrected;
    } else if (std::abs(e) <= o.tolerance_rad) {
      EXPECT_EQ(u, 0.0);
      ++let_be;
    }
  }
  EXPECT_GT(corrected, 20);
  EXPECT_GT(let_be, 5);
}

TEST(ScoopPerson, WithoutNoiseOrDelayItsPlanIsTheFieldExpertsOnTheSameState) {
  // What cubedagger-scoop-person --compare relies on: the person's goal and decision are the
  // field rule's on its estimate, which without noise or delay is the robot's pose and balls.
  // The one difference: the person judges the net frame from the pose's joints, the simulator
  // from the body frame of its last physics substep (a few mm apart while the torso moves), so
  // near the rule's ramps their goals may differ by a little.
  ScoopRobot robot(config());
  PersonOptions o;
  o.seed = 13;
  o.delay_ms = 0;
  o.observation_noise_ratio = 0;
  o.motor_noise_ratio = 0;
  ScoopPerson p(robot, speed_limits(robot), o);
  VecF obs;
  robot.reset(5, obs);
  int same_decision = 0, close = 0;
  const int steps = 300;
  for (int t = 0; t < steps; ++t) {
    ReactiveScoopExpert::Decision d{};
    const Vec goal = ReactiveScoopExpert::field_target(robot.privileged(), robot, &d);
    const Vec& u = p.step();
    double gap = 0;
    for (int i = 0; i < kPoseDim; ++i)
      gap = std::max(gap,
                     std::abs(p.goal()[i] - std::clamp(goal[i], robot.pose_lower()[std::size_t(i)],
                                                       robot.pose_upper()[std::size_t(i)])));
    close += gap < 0.005 ? 1 : 0;
    same_decision += p.decision() == d ? 1 : 0;
    robot.step(u, obs);
  }
  EXPECT_GE(close, steps * 9 / 10);
  EXPECT_GE(same_decision, steps * 95 / 100);
  std::printf("goal within 5 mm on %d of %d steps, same decision on %d\n", close, steps,
              same_decision);
}

namespace {

// The person alone at the robot for `steps` steps: the RMS error of its estimate of the present
// pose (x, y, z, m) and of where the balls the robot holds lie in the net's frame (m).
struct EstimateError {
  double pose = 0, held_balls = 0;
  int held_steps = 0;
  int judged_out = 0;  ///< of those, the steps the person judged the ball out of the net
};
EstimateError estimate_error(const PersonOptions& o, int steps) {
  ScoopRobot robot(config());
  PersonTeacher person(robot, o);
  VecF obs;
  Vec u;
  robot.reset(4, obs);
  person.reset();
  double pose_sq = 0, ball_sq = 0;
  int n = 0;
  EstimateError out;
  for (int t = 0; t < steps; ++t) {
    person.act(obs, u);
    if (t > person.person().delay_steps()) {
      const Percept truth = percept_of(robot);
      const Percept& seen = person.person().estimate();
      pose_sq += (seen.pose.head<3>() - truth.pose.head<3>()).squaredNorm() / 3;
      ++n;
      // Where the plan looks: each ball in the net's frame, for the balls the net holds.
      const PrivilegedObservation p = robot.privileged();
      for (int b = 0; b < kBalls; ++b) {
        if (!p.in_net[std::size_t(b)]) continue;
        const Eigen::Vector3d mine =
            ScoopRobot::in_net_frame(seen.pose, seen.balls[std::size_t(b)]);
        ball_sq += (mine - p.ball_in_net_frame[std::size_t(b)]).squaredNorm() / 3;
        out.judged_out += ScoopRobot::inside_net_box(mine) ? 0 : 1;
        ++out.held_steps;
      }
    }
    robot.step(u, obs);
  }
  out.pose = std::sqrt(pose_sq / n);
  out.held_balls = out.held_steps > 0 ? std::sqrt(ball_sq / out.held_steps) : 0.0;
  return out;
}

PersonOptions almost_noiseless() {
  PersonOptions o;
  o.seed = 21;
  o.observation_noise_ratio = 1e-4;
  o.motor_noise_ratio = 0;
  return o;
}

}  // namespace

TEST(ScoopPerson, TheInternalModelPredictsThePresentPoseOverTheDelay) {
  // With almost no noise, the present predicted from 200 ms old percepts and the person's own
  // commands through the internal model (the lag, the robot's filter and servo, the bounds) is
  // within a few millimetres of the robot's (docs/person.md, changes 3 and 5: 3.5 cm without
  // the servo in the model); both optimal-control predictors do it.
  for (PersonPredictor kind : {PersonPredictor::kInternalModel, PersonPredictor::kOptimalControl}) {
    PersonOptions o = almost_noiseless();
    o.predictor = kind;
    const EstimateError e = estimate_error(o, 600);
    EXPECT_LT(e.pose, 0.01) << to_string(kind);
  }
}

TEST(ScoopPerson, ABallInTheNetIsPredictedToMoveWithTheNet) {
  // Change 6: a ball the person sees in the net goes where the net goes over the delay; without
  // it the ball's constant-velocity prediction lags the carried ball, and the plan, judging
  // which balls are in the net, takes a held ball for one outside (the mechanism that kept the
  // person's plan flipping between lowering and raising).
  PersonOptions carried = almost_noiseless();
  PersonOptions left = carried;
  left.carry_balls = false;
  const EstimateError with = estimate_error(carried, 600), without = estimate_error(left, 600);
  ASSERT_GT(with.held_steps, 30) << "no ball was held: the comparison says nothing";
  ASSERT_GT(without.held_steps, 30);
  const double out_with = double(with.judged_out) / with.held_steps;
  const double out_without = double(without.judged_out) / without.held_steps;
  std::printf(
      "held ball judged out of the net: %.3f carried, %.3f constant velocity; RMS error "
      "in the net's frame %.4f, %.4f m\n",
      out_with, out_without, with.held_balls, without.held_balls);
  EXPECT_LT(out_with, 0.5 * out_without);
}

TEST(ScoopRobot, TheServoLagIsTheActuatorsDampingOverItsStiffness) {
  // resources/models/scoop.xml: kp 3000, kv 200 on x, y, z; 150, 7 on the angles.
  ScoopRobot robot(config());
  const std::array<double, kPoseDim> lag = robot.servo_lag_s();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(lag[std::size_t(i)], 200.0 / 3000.0, 1e-12);
  for (int i = 3; i < kPoseDim; ++i) EXPECT_NEAR(lag[std::size_t(i)], 7.0 / 150.0, 1e-12);
}

TEST(ScoopPerson, NamesItsPredictorsAndRefusesBadModelOptions) {
  for (PersonPredictor kind : {PersonPredictor::kInternalModel, PersonPredictor::kConstantVelocity,
                               PersonPredictor::kOptimalControl})
    EXPECT_EQ(person_predictor_from_string(to_string(kind)), kind);
  try {
    person_predictor_from_string("kalman");
    ADD_FAILURE() << "an unknown predictor was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("internal-model"), std::string::npos) << e.what();
  }
  ScoopRobot robot(config());
  PersonOptions o;
  o.disturbance_time_s = 0;
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
  o = {};
  o.disturbance_deviation = -0.1;
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
  o = {};
  o.press_speed_m_s = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ScoopPerson(robot, speed_limits(robot), o), std::invalid_argument);
}
