// Augmented random search improves a linear policy and is reproducible for a seed.

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "cubedagger/sim/ars.hpp"

namespace cubedagger::sim {
namespace {

ArsOptions small_run() {
  ArsOptions o;
  o.directions = 8;
  o.top = 4;
  o.step = 0.05;
  o.noise = 0.1;
  o.seed = 3;
  o.max_iterations = 12;
  o.eval_every = 1;
  o.eval_seeds = 3;
  return o;
}

TEST(Ars, ImprovesThePendulumPolicyAndKeepsTheBest) {
  std::vector<double> evaluations;
  const LinearPolicy best = train_ars(
      "pendulum", small_run(), {},
      [&](const ArsProgress& p, const LinearPolicy&) { evaluations.push_back(p.evaluation); });
  ASSERT_EQ(evaluations.size(), 12u);
  const double best_eval = *std::max_element(evaluations.begin(), evaluations.end());
  EXPECT_GT(best_eval, evaluations.front() + 300.0) << "first " << evaluations.front();
  EXPECT_EQ(best.observation_dim(), 3);
  EXPECT_EQ(best.action_dim(), 1);
  EXPECT_GT(best.weights.cwiseAbs().sum(), 0.0);
}

TEST(Ars, SameSeedSamePolicy) {
  ArsOptions o = small_run();
  o.max_iterations = 3;
  const LinearPolicy a = train_ars("pendulum", o);
  const LinearPolicy b = train_ars("pendulum", o);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.mean, b.mean);
}

TEST(Ars, RejectsBadOptions) {
  ArsOptions o = small_run();
  o.top = 9;  // more than the directions
  EXPECT_THROW(train_ars("pendulum", o), std::invalid_argument);
  o = small_run();
  o.max_iterations = 0;
  o.minutes = 0;  // unbounded
  EXPECT_THROW(train_ars("pendulum", o), std::invalid_argument);
  LinearPolicy wrong;
  wrong.mean = Vec::Zero(5);
  wrong.stddev = Vec::Ones(5);
  wrong.weights = Mat::Zero(1, 5);
  wrong.bias = Vec::Zero(1);
  EXPECT_THROW(train_ars("pendulum", small_run(), wrong), std::invalid_argument);
}

}  // namespace
}  // namespace cubedagger::sim
