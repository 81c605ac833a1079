#include <gtest/gtest.h>

#include "cubedagger/random.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"

using cubedagger::Rng;
using cubedagger::Vec;
using cubedagger::VecF;
using namespace cubedagger::scoop;

namespace {

ScoopConfig config() {
  ScoopConfig c;
  c.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  // The expert is done within 20 s; a shorter episode keeps the test fast.
  c.episode_steps = 600;
  return c;
}

}  // namespace

TEST(ScoopExpert, ScoopsAtLeastTwoOfThreeOnMostSeedsInThePapersOrder) {
  ScoopRobot r(config());
  ScoopExpert expert(r);
  VecF obs;
  Vec a;
  int good = 0;
  const int seeds = 5;
  for (int seed = 0; seed < seeds; ++seed) {
    r.reset(std::uint64_t(seed), obs);
    expert.reset();
    int order[3] = {-1, -1, -1};
    for (int t = 0; t < r.episode_steps(); ++t) {
      expert.act(obs, a);
      ASSERT_EQ(a.size(), 6);
      ASSERT_LE(a.cwiseAbs().maxCoeff(), 1.0);
      r.step(a, obs);
      const auto p = r.privileged();
      for (int b = 0; b < kBalls; ++b) {
        if (p.scooped[b] && order[b] < 0) order[b] = t;
      }
    }
    if (r.score() >= 2) ++good;
    // Front before right before left, for the balls it got.
    if (order[0] >= 0 && order[1] >= 0) {
      EXPECT_LT(order[0], order[1]) << "seed " << seed;
    }
    if (order[1] >= 0 && order[2] >= 0) {
      EXPECT_LT(order[1], order[2]) << "seed " << seed;
    }
  }
  EXPECT_GE(good, 4) << "the expert scooped at least 2 balls on only " << good << " of " << seeds
                     << " seeds";
}

TEST(ScoopExpert, IsDeterministic) {
  ScoopRobot r1(config()), r2(config());
  ScoopExpert e1(r1), e2(r2);
  VecF o1, o2;
  Vec a1, a2;
  r1.reset(3, o1);
  r2.reset(3, o2);
  e1.reset();
  e2.reset();
  for (int t = 0; t < 200; ++t) {
    e1.act(o1, a1);
    e2.act(o2, a2);
    ASSERT_EQ(a1, a2) << "step " << t;
    r1.step(a1, o1);
    r2.step(a2, o2);
  }
  EXPECT_EQ(r1.torso_pose(), r2.torso_pose());
}

TEST(ScoopExpert, RandomPolicyScoopsAlmostNothing) {
  ScoopRobot r(config());
  VecF obs;
  Vec a(6);
  Rng rng(11);
  int total = 0;
  for (int seed = 0; seed < 3; ++seed) {
    r.reset(100 + std::uint64_t(seed), obs);
    for (int t = 0; t < r.episode_steps(); ++t) {
      for (int i = 0; i < 6; ++i) a[i] = rng.uniform(-1.0, 1.0);
      r.step(a, obs);
    }
    total += r.score();
  }
  EXPECT_LE(total, 1);
}

// The state-feedback experts: three balls on most seeds, and an action that depends on the
// state alone (the same positions give the same label whatever came before).
class StateFeedbackExpert : public ::testing::TestWithParam<ScoopExpertKind> {};

// Seeds of 4 on which the expert of `kind` scoops all three balls within 400 steps.
int seeds_with_all_three(ScoopExpertKind kind, const ScoopConfig& c) {
  ScoopRobot r(c);
  const auto expert = make_scoop_expert(kind, r);
  VecF obs;
  Vec a;
  int all_three = 0;
  for (int seed = 0; seed < 4; ++seed) {
    r.reset(std::uint64_t(20 + seed), obs);
    expert->reset();
    for (int t = 0; t < 400; ++t) {
      expert->act(obs, a);
      EXPECT_LE(a.cwiseAbs().maxCoeff(), 1.0);
      r.step(a, obs);
    }
    if (r.score() == kBalls) ++all_three;
  }
  return all_three;
}

TEST_P(StateFeedbackExpert, ScoopsAllThreeOnMostSeeds) {
  const int all_three = seeds_with_all_three(GetParam(), config());
  EXPECT_GE(all_three, 3) << to_string(GetParam()) << " scooped all three balls on only "
                          << all_three << " of 4 seeds within 400 steps";
}

TEST_P(StateFeedbackExpert, ScoopsAllThreeInTheInViewLayout) {
  ScoopConfig c = config();
  c.balls = BallLayout::kInView;
  const int all_three = seeds_with_all_three(GetParam(), c);
  EXPECT_GE(all_three, 3) << to_string(GetParam()) << " scooped all three balls on only "
                          << all_three << " of 4 seeds within 400 steps (in-view layout)";
}

TEST_P(StateFeedbackExpert, ItsLabelIsAFunctionOfTheStateAlone) {
  ScoopRobot r(config()), copy(config());
  const auto e1 = make_scoop_expert(GetParam(), r);
  const auto e2 = make_scoop_expert(GetParam(), copy);
  VecF obs, obs2;
  Vec a, a_copy;
  r.reset(5, obs);
  e1->reset();
  copy.reset(99, obs2);
  for (int t = 0; t < 300; ++t) {
    e1->act(obs, a);
    if (t % 25 == 0) {
      // A second robot, another history, placed where the first one stands now.
      copy.set_torso_pose(r.torso_pose());
      const PrivilegedObservation p = r.privileged();
      for (int b = 0; b < kBalls; ++b) copy.place_ball(b, p.ball_position[std::size_t(b)]);
      e2->reset();
      e2->act(obs2, a_copy);
      EXPECT_LT((a - a_copy).cwiseAbs().maxCoeff(), 1e-9) << "step " << t;
    }
    r.step(a, obs);
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, StateFeedbackExpert,
                         ::testing::Values(ScoopExpertKind::kReactive, ScoopExpertKind::kField),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// Without delay the anticipating teacher is its inner expert; with a lookahead its label is the
// inner expert's label in the state that its own last labels lead to.
TEST(AnticipatingScoopTeacher, LabelsTheStateItsLastLabelsLeadTo) {
  ScoopConfig c = config();
  c.action = ScoopActionMode::kRate;
  ScoopRobot robot(c), check(c);
  AnticipatingScoopTeacher now(ScoopExpertKind::kField, robot, true, 0);
  AnticipatingScoopTeacher ahead(ScoopExpertKind::kField, robot, true, 3);
  const auto plain = make_scoop_expert(ScoopExpertKind::kField, robot, true);
  const auto on_check = make_scoop_expert(ScoopExpertKind::kField, check, true);
  EXPECT_THROW(AnticipatingScoopTeacher(ScoopExpertKind::kField, robot, true, -1),
               std::invalid_argument);
  VecF obs, unused;
  robot.reset(21, obs);
  now.reset();
  ahead.reset();
  Vec a_now, a_plain, a_ahead, a_check;
  std::vector<Vec> given;
  for (int t = 0; t < 60; ++t) {
    now.act(obs, a_now);
    plain->act(obs, a_plain);
    EXPECT_EQ(a_now, a_plain) << "step " << t;
    // The prediction: the robot's state stepped by the last (up to) 3 labels of `ahead`.
    check.copy_state_from(robot);
    for (const Vec& g : given) check.step(g, unused);
    on_check->act(obs, a_check);
    ahead.act(obs, a_ahead);
    EXPECT_EQ(a_ahead, a_check) << "step " << t;
    given.push_back(a_ahead);
    if (given.size() > 3) given.erase(given.begin());
    robot.step(a_plain, obs);
  }
  EXPECT_NE(ahead.name().find("anticipating"), std::string::npos);
}

TEST(ScoopExpertKind, NamesRoundTripAndUnknownNamesAreRefused) {
  for (auto k : {ScoopExpertKind::kPhased, ScoopExpertKind::kReactive, ScoopExpertKind::kField})
    EXPECT_EQ(scoop_expert_from_string(to_string(k)), k);
  try {
    scoop_expert_from_string("clever");
    FAIL() << "an unknown expert was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("field"), std::string::npos) << e.what();
  }
}

TEST(RateLimitedScoopExpert, EachLabelIsTheTargetOneBoundedStepTowardTheGoal) {
  ScoopRobot r(config());
  const auto goal_expert = make_scoop_expert(ScoopExpertKind::kField, r);
  RateLimitedScoopExpert expert(*goal_expert, r);
  VecF obs;
  Vec a, goal;
  r.reset(1, obs);
  expert.reset();
  // x moves at most 0.6 m/s over half a range of 1 m per 1/30 s; yaw 1.5 rad/s over 2 rad.
  EXPECT_NEAR(expert.step()[0], 0.6 / 30.0 / 1.0, 1e-12);
  EXPECT_NEAR(expert.step()[5], 1.5 / 30.0 / 2.0, 1e-12);
  int moved = 0;
  for (int t = 0; t < 400; ++t) {
    const Vec target = r.to_normalised(r.target());
    goal_expert->act(obs, goal);
    expert.act(obs, a);
    for (int i = 0; i < kPoseDim; ++i) {
      ASSERT_LE(std::abs(a[i] - target[i]), expert.step()[i] + 1e-12) << "step " << t;
      // Toward the goal, never past it.
      ASSERT_LE(std::abs(goal[i] - a[i]), std::abs(goal[i] - target[i]) + 1e-12);
    }
    if ((a - target).cwiseAbs().maxCoeff() > 1e-6) ++moved;
    r.step(a, obs);
  }
  EXPECT_GT(moved, 50);
  EXPECT_EQ(r.score(), kBalls) << "the rate-limited expert should still scoop all three";
}

TEST(RateLimitedScoopExpert, WithRateActionsItsLabelIsTheSameMoveAsAFractionOfTheLargest) {
  ScoopConfig rc = config();
  rc.action = ScoopActionMode::kRate;
  ScoopRobot target_robot(config()), rate_robot(rc);
  const auto on_target = make_scoop_expert(ScoopExpertKind::kField, target_robot, true);
  const auto on_rate = make_scoop_expert(ScoopExpertKind::kField, rate_robot, true);
  VecF obs, obs_rate;
  Vec a, rate;
  target_robot.reset(3, obs);
  rate_robot.reset(3, obs_rate);
  on_target->reset();
  on_rate->reset();
  int saturated = 0;
  for (int t = 0; t < 400; ++t) {
    on_target->act(obs, a);
    on_rate->act(obs_rate, rate);
    ASSERT_LE(rate.cwiseAbs().maxCoeff(), 1.0) << "step " << t;
    // Both robots move the same way: the rate robot's target moves by rate x rate_step.
    const Vec moved = target_robot.to_normalised(target_robot.target()) +
                      rate.cwiseProduct(rate_robot.rate_step());
    ASSERT_LT((moved - a).cwiseAbs().maxCoeff(), 1e-9) << "step " << t;
    if (rate.cwiseAbs().maxCoeff() > 0.999) ++saturated;
    target_robot.step(a, obs);
    rate_robot.step(rate, obs_rate);
  }
  EXPECT_GT(saturated, 50) << "travel is at the speed limit, a rate of 1";
  EXPECT_EQ(rate_robot.score(), kBalls);
  EXPECT_EQ(target_robot.score(), kBalls);
}

TEST(RateLimitedScoopExpert, GoalLabelsOnARobotWithRateActionsAreRefused) {
  ScoopConfig rc = config();
  rc.action = ScoopActionMode::kRate;
  ScoopRobot r(rc);
  try {
    make_scoop_expert(ScoopExpertKind::kField, r, false);
    FAIL() << "goal labels were accepted for rate actions";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate labels"), std::string::npos) << e.what();
  }
}
