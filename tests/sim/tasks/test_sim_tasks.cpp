// Each task's reset, observation and reward, and each expert against a random policy.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cubedagger/random.hpp"
#include "cubedagger/sim/mujoco_task.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {
namespace {

MujocoTask& as_mujoco(Environment& env) { return dynamic_cast<MujocoTask&>(env); }

double run_episode(Environment& env, Expert* expert, std::uint64_t seed, int steps) {
  VecF obs;
  env.reset(seed, obs);
  if (expert != nullptr) expert->reset();
  Rng rng(seed + 1000);
  Vec a(env.action_dim());
  double score = 0;
  for (int t = 0; t < steps; ++t) {
    if (expert != nullptr) {
      expert->act(obs, a);
    } else {
      for (int i = 0; i < a.size(); ++i) a[i] = rng.uniform(-1.0, 1.0);
    }
    EXPECT_EQ(a.size(), env.action_dim());
    EXPECT_LE(a.cwiseAbs().maxCoeff(), 1.0);
    const auto r = env.step(a, obs);
    score += r.reward;
    if (r.terminated) break;
  }
  return score;
}

// A task and its expert, the task reset with `seed`: the expert drives it one step at a time.
struct ExpertDriving {
  explicit ExpertDriving(const std::string& task, std::uint64_t seed = 0)
      : env(make_task(task)), expert(make_expert(task)) {
    env->reset(seed, obs);
  }
  // The expert's action on the current observation, stepped.
  Environment::StepResult step() {
    expert->act(obs, a);
    return env->step(a, obs);
  }
  std::unique_ptr<Environment> env;
  std::unique_ptr<Expert> expert;
  VecF obs;
  Vec a;
};

class EveryTask : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryTask, ResetIsDeterministicPerSeed) {
  auto env = make_task(GetParam());
  VecF a, b, c;
  env->reset(7, a);
  env->reset(8, c);
  env->reset(7, b);
  ASSERT_EQ(a.size(), env->observation_dim());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_TRUE(a.allFinite());
  EXPECT_GT(env->observation_dim(), 0);
  EXPECT_LE(env->observation_dim(), 60);
  EXPECT_NEAR(env->control_period_s(), 0.05, 1e-9);
  // Stepping twice from the same seed with the same actions gives the same trajectory.
  Vec act = Vec::Constant(env->action_dim(), 0.3);
  VecF o1, o2;
  env->reset(3, o1);
  for (int t = 0; t < 20; ++t) env->step(act, o1);
  env->reset(3, o2);
  for (int t = 0; t < 20; ++t) env->step(act, o2);
  EXPECT_EQ(o1, o2);
}

TEST_P(EveryTask, ExpertBeatsRandomByAWideMargin) {
  auto env = make_task(GetParam());
  auto expert = make_expert(GetParam());
  const int steps = std::min(env->episode_steps(), 200);
  double expert_score = 0, random_score = 0;
  for (std::uint64_t seed = 0; seed < 3; ++seed) {
    expert_score += run_episode(*env, expert.get(), seed, steps);
    random_score += run_episode(*env, nullptr, seed, steps);
  }
  const double margin = 0.3 * std::abs(random_score) + 20.0;
  EXPECT_GT(expert_score, random_score + margin)
      << "expert " << expert_score << " random " << random_score;
}

TEST_P(EveryTask, ExpertIsADeterministicFunctionOfTheObservation) {
  auto env = make_task(GetParam());
  auto e1 = make_expert(GetParam());
  auto e2 = make_expert(GetParam());
  VecF obs;
  env->reset(2, obs);
  e1->reset();
  e2->reset();
  Vec a1, a2;
  for (int t = 0; t < 30; ++t) {
    e1->act(obs, a1);
    e2->act(obs, a2);
    ASSERT_EQ(a1, a2);
    env->step(a1, obs);
  }
}

INSTANTIATE_TEST_SUITE_P(Sim, EveryTask, ::testing::ValuesIn(task_names()), [](const auto& info) {
  std::string n = info.param;
  for (auto& ch : n) ch = ch == '-' ? '_' : ch;
  return n;
});

TEST(Pendulum, RewardIsZeroUprightAndPenalisesAngleRateAndEffort) {
  auto env = make_task("pendulum");
  auto& task = as_mujoco(*env);
  VecF obs;
  const Vec zero = Vec::Zero(1);
  auto reward_at = [&](double th, double w, double a) {
    task.set_state(Vec::Constant(1, th), Vec::Constant(1, w), obs);
    return task.evaluate(Vec::Constant(1, a)).reward;
  };
  EXPECT_DOUBLE_EQ(reward_at(0, 0, 0), 0.0);
  EXPECT_NEAR(reward_at(std::numbers::pi, 0, 0), -std::numbers::pi * std::numbers::pi, 1e-9);
  EXPECT_NEAR(reward_at(2 * std::numbers::pi + 0.5, 0, 0), -0.25, 1e-9);  // angle is wrapped
  EXPECT_NEAR(reward_at(0, 2, 0), -0.4, 1e-9);
  EXPECT_NEAR(reward_at(0, 0, 1), -0.01, 1e-9);
  EXPECT_NEAR(reward_at(0, 0, 5), -0.01, 1e-9);  // actions are clipped to [-1, 1]
  // The observation is (cos, sin, rate).
  task.set_state(Vec::Constant(1, 0.3), Vec::Constant(1, -1.5), obs);
  EXPECT_NEAR(obs[0], std::cos(0.3), 1e-6);
  EXPECT_NEAR(obs[1], std::sin(0.3), 1e-6);
  EXPECT_NEAR(obs[2], -1.5, 1e-6);
  // Resets start near hanging down.
  env->reset(5, obs);
  EXPECT_LT(obs[0], -0.9);
  EXPECT_EQ(env->episode_steps(), 200);
}

TEST(Pendulum, ExpertSwingsUpAndHolds) {
  ExpertDriving run("pendulum");
  for (int t = 0; t < run.env->episode_steps(); ++t) run.step();
  EXPECT_GT(run.obs[0], 0.99);           // upright at the end
  EXPECT_LT(std::abs(run.obs[2]), 0.1);  // at rest
}

}  // namespace
}  // namespace cubedagger::sim

namespace cubedagger::sim {
namespace {

TEST(Pusher, RewardIsMinusDistancesAndEffort) {
  auto env = make_task("pusher");
  auto& task = as_mujoco(*env);
  const auto* m = task.model();
  VecF obs;
  env->reset(4, obs);
  ASSERT_EQ(obs.size(), 23);
  // The object starts at least 0.17 m from the goal (x, y).
  EXPECT_GE(std::hypot(obs[17] - obs[20], obs[18] - obs[21]), 0.17 - 1e-6);
  const Vec zero = Vec::Zero(7);
  Vec qpos = Eigen::Map<const Vec>(task.data()->qpos, m->nq);
  const Vec qvel = Vec::Zero(m->nv);
  // Object exactly on the goal (x, y): only the fingertip distance and the height offset of the
  // goal marker remain.
  qpos[7] = 0;
  qpos[8] = 0;
  task.set_state(qpos, qvel, obs);
  const Eigen::Vector3f tip = obs.segment<3>(14), object = obs.segment<3>(17),
                        goal = obs.segment<3>(20);
  const double expected = -(object - goal).norm() - 0.5 * (tip - object).norm();
  EXPECT_NEAR(task.evaluate(zero).reward, expected, 1e-5);
  EXPECT_NEAR(task.evaluate(Vec::Ones(7)).reward, expected - 0.7, 1e-5);
  // Moving the object 0.2 m away from the goal costs about 0.2 per step.
  qpos[7] = -0.2;
  task.set_state(qpos, qvel, obs);
  EXPECT_LT(task.evaluate(zero).reward, expected - 0.1);
  EXPECT_FALSE(task.evaluate(zero).terminated);
}

TEST(Pusher, ExpertBringsTheObjectToTheGoal) {
  ExpertDriving run("pusher");
  const VecF& obs = run.obs;
  const double start = std::hypot(obs[17] - obs[20], obs[18] - obs[21]);
  for (int t = 0; t < run.env->episode_steps(); ++t) run.step();
  const double end = std::hypot(obs[17] - obs[20], obs[18] - obs[21]);
  EXPECT_LT(end, 0.05) << "from " << start;
}

TEST(Pusher, ExpertReachTorquesDoNotDependOnTheObservedJointRates) {
  // Along an episode, the observed rates of the pan, lift, elbow and wrist-flex joints are
  // replaced by others: their actions stay the same (the roll joints' hold is a PD law).
  ExpertDriving run("pusher", 5);
  auto& [env, expert, obs, a] = run;
  Vec b;
  Rng rng(11);
  for (int t = 0; t < env->episode_steps(); ++t) {
    expert->act(obs, a);
    if (t % 10 == 0) {
      VecF other = obs;
      for (const int j : {0, 1, 3, 5}) other[7 + j] = static_cast<float>(rng.uniform(-2.0, 2.0));
      expert->act(other, b);
      for (const int j : {0, 1, 3, 5}) EXPECT_EQ(a[j], b[j]) << "step " << t << ", joint " << j;
    }
    env->step(a, obs);
  }
}

TEST(Pusher, ExpertScoresOnHeldApartSeeds) {
  // Seeds outside those of the study's baselines (1000...) and runs (0-20).
  ExpertDriving run("pusher");
  Environment& env = *run.env;
  VecF& obs = run.obs;
  for (const std::uint64_t seed : {7001, 7002, 7003}) {
    env.reset(seed, obs);
    const Vec zero = Vec::Zero(7);
    double score = 0, zero_score = 0;
    for (int t = 0; t < env.episode_steps(); ++t) score += run.step().reward;
    const double end = std::hypot(obs[17] - obs[20], obs[18] - obs[21]);
    env.reset(seed, obs);
    for (int t = 0; t < env.episode_steps(); ++t) zero_score += env.step(zero, obs).reward;
    EXPECT_LT(end, 0.05) << "seed " << seed;
    // The zero action scores about -128 and the expert about -42 (docs/tasks.md).
    EXPECT_GT(score - zero_score, 50)
        << "seed " << seed << ": " << score << " against " << zero_score;
  }
}

TEST(HalfCheetahHeadstand, RewardFavoursHeadDownAndForwardMotion) {
  auto env = make_task("halfcheetah-headstand");
  auto& task = as_mujoco(*env);
  EXPECT_DOUBLE_EQ(env->disturbance_scale(), 0.5);
  EXPECT_EQ(env->observation_dim(), 17);
  EXPECT_EQ(env->action_dim(), 6);
  VecF obs;
  const Vec zero = Vec::Zero(6);
  Vec qpos = Vec::Zero(9), qvel = Vec::Zero(9);
  qpos[1] = 0.5;
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, 0.0, 1e-9);  // level torso, at rest
  qpos[2] = std::numbers::pi / 2;                      // pitched head-first down
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, 3.0, 1e-9);
  qpos[2] = -std::numbers::pi / 2;  // head up
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, -3.0, 1e-9);
  qpos[2] = std::numbers::pi / 2;
  qvel[0] = 2.0;  // forward, m/s
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, 5.0, 1e-9);
  EXPECT_NEAR(task.evaluate(Vec::Ones(6)).reward, 5.0 - 0.6, 1e-9);
  EXPECT_NEAR(obs[1], std::numbers::pi / 2, 1e-6);  // rooty is observed
  EXPECT_NEAR(obs[8], 0.2, 1e-6);  // rootx velocity is observed, in units of 10 m/s
}

TEST(HalfCheetahHeadstand, AFallOffTheHeadEndsTheEpisode) {
  auto env = make_task("halfcheetah-headstand");
  auto& task = as_mujoco(*env);
  VecF obs;
  env->reset(0, obs);
  Vec qpos = Vec::Zero(9), qvel = Vec::Zero(9);
  qpos[1] = 0.5;
  task.set_state(qpos, qvel, obs);  // level torso
  const Vec zero = Vec::Zero(6);
  EXPECT_FALSE(task.evaluate(zero).terminated);  // t = 0: still time to tip over
  Vec a = Vec::Zero(6);
  bool ended = false;
  for (int t = 0; t < 100 && !ended; ++t) ended = env->step(a, obs).terminated;
  EXPECT_TRUE(ended) << "a cheetah that never stands on its head is a fall once it settled";
}

TEST(HalfCheetahHeadstand, ExpertStandsOnItsHeadAndMovesForward) {
  ExpertDriving run("halfcheetah-headstand");
  double head_down_steps = 0, x_start = as_mujoco(*run.env).data()->qpos[0];
  const int steps = 200;
  for (int t = 0; t < steps; ++t) {
    run.step();
    if (t >= 50 && std::sin(run.obs[1]) > 0.8) ++head_down_steps;  // pitch within ~37 deg of down
  }
  EXPECT_GT(head_down_steps, 0.9 * (steps - 50));
  EXPECT_GT(as_mujoco(*run.env).data()->qpos[0] - x_start, 3.0);  // m in 10 s
}

TEST(HexaAnt, RewardTerminationAndPhase) {
  auto env = make_task("hexaant");
  auto& task = as_mujoco(*env);
  EXPECT_EQ(env->action_dim(), 18);
  VecF obs;
  env->reset(1, obs);
  ASSERT_EQ(obs.size(), 33);
  EXPECT_NEAR(obs[31], 0.0f, 1e-6);  // sin of the gait phase at t = 0
  EXPECT_NEAR(obs[32], 1.0f, 1e-6);
  // Every joint angle is observed, in actuator order, after the torso's 13 entries.
  for (int j = 0; j < 18; ++j) {
    EXPECT_FLOAT_EQ(obs[13 + j], static_cast<float>(as_mujoco(*env).data()->qpos[7 + j])) << j;
  }
  const auto* m = task.model();
  Vec qpos = Eigen::Map<const Vec>(m->qpos0, m->nq);
  Vec qvel = Vec::Zero(m->nv);
  const Vec zero = Vec::Zero(18);
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, 0.05, 1e-9);  // standing earns little
  EXPECT_FALSE(task.evaluate(zero).terminated);
  qvel[0] = 1.0;  // forward
  task.set_state(qpos, qvel, obs);
  EXPECT_NEAR(task.evaluate(zero).reward, 1.05, 1e-9);
  EXPECT_NEAR(task.evaluate(Vec::Ones(18)).reward, 1.05 - 0.9, 1e-9);
  qvel[0] = 0;
  // Upside down: terminated, no healthy reward.
  qpos[3] = 0;
  qpos[4] = 1;  // quaternion (0, 1, 0, 0): half turn about x
  task.set_state(qpos, qvel, obs);
  EXPECT_TRUE(task.evaluate(zero).terminated);
  EXPECT_NEAR(task.evaluate(zero).reward, 0.0, 1e-9);
  EXPECT_NEAR(obs[11], -1.0f, 1e-5);
  // Too low: terminated.
  qpos = Eigen::Map<const Vec>(m->qpos0, m->nq);
  qpos[2] = 0.05;
  task.set_state(qpos, qvel, obs);
  EXPECT_TRUE(task.evaluate(zero).terminated);
}

TEST(HexaAnt, ExpertWalksForwardStraight) {
  ExpertDriving run("hexaant");
  for (int t = 0; t < 200; ++t) ASSERT_FALSE(run.step().terminated) << "fell at step " << t;
  const auto* d = as_mujoco(*run.env).data();
  EXPECT_GT(d->qpos[0], 1.5);             // m in 10 s
  EXPECT_LT(std::abs(d->qpos[1]), 0.5);   // little drift sideways
  EXPECT_LT(std::abs(run.obs[12]), 0.3);  // heading stays near +x
}

}  // namespace
}  // namespace cubedagger::sim
