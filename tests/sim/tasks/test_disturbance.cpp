// The paper's disturbance rule: rate 5 % per dimension and step, uniform within the scale.

#include <gtest/gtest.h>

#include <string>

#include "cubedagger/sim/disturbance.hpp"
#include "cubedagger/sim/tasks.hpp"

namespace cubedagger::sim {
namespace {

TEST(Disturbance, ReplacesAboutFivePercentWithinBounds) {
  Rng rng(3);
  const int steps = 40000, dims = 6;
  long replaced = 0;
  double max_abs = 0, sum = 0, sum_sq = 0;
  for (int t = 0; t < steps; ++t) {
    Vec a = Vec::Constant(dims, 7.0);  // a sentinel outside the scale
    const int n = apply_disturbance(a, 0.5, rng);
    int changed = 0;
    for (int i = 0; i < dims; ++i) {
      if (a[i] != 7.0) {
        ++changed;
        max_abs = std::max(max_abs, std::abs(a[i]));
        sum += a[i];
        sum_sq += a[i] * a[i];
      }
    }
    ASSERT_EQ(n, changed);
    replaced += n;
  }
  const double rate = static_cast<double>(replaced) / (steps * dims);
  // 240000 Bernoulli(0.05) draws: standard error 4.4e-4.
  EXPECT_NEAR(rate, 0.05, 0.003);
  EXPECT_LE(max_abs, 0.5);
  EXPECT_GT(max_abs, 0.49);
  // Uniform on [-0.5, 0.5]: mean 0, variance 1/12 * 1^2.
  EXPECT_NEAR(sum / replaced, 0.0, 0.01);
  EXPECT_NEAR(sum_sq / replaced, 1.0 / 12.0, 0.004);
}

TEST(Disturbance, PerDimensionScalesAndArgumentChecks) {
  Rng rng(5);
  const Vec scale = (Vec(3) << 1.0, 0.0, 0.25).finished();
  for (int t = 0; t < 5000; ++t) {
    Vec a = Vec::Constant(3, 9.0);
    apply_disturbance(a, scale, rng, 0.5);
    if (a[0] != 9.0) {
      EXPECT_LE(std::abs(a[0]), 1.0);
    }
    if (a[1] != 9.0) {
      EXPECT_EQ(a[1], 0.0);
    }
    if (a[2] != 9.0) {
      EXPECT_LE(std::abs(a[2]), 0.25);
    }
  }
  Vec a = Vec::Zero(3);
  EXPECT_THROW(apply_disturbance(a, Vec::Ones(2), rng), std::invalid_argument);
  EXPECT_THROW(apply_disturbance(a, -1.0, rng), std::invalid_argument);
  EXPECT_THROW(apply_disturbance(a, 1.0, rng, 1.5), std::invalid_argument);
  // Probability 0 never changes anything, 1 always does.
  Vec b = Vec::Constant(3, 4.0);
  EXPECT_EQ(apply_disturbance(b, 1.0, rng, 0.0), 0);
  EXPECT_EQ(b, Vec::Constant(3, 4.0));
  EXPECT_EQ(apply_disturbance(b, 1.0, rng, 1.0), 3);
}

TEST(Disturbance, ScaleComesFromTheTask) {
  for (const auto& name : task_names()) {
    auto env = make_task(name);
    const double expected = name == "halfcheetah-headstand" ? 0.5 : 1.0;
    EXPECT_DOUBLE_EQ(env->disturbance_scale(), expected) << name;
    Rng rng(11);
    double max_abs = 0;
    for (int t = 0; t < 4000; ++t) {
      Vec a = Vec::Zero(env->action_dim());
      apply_disturbance(*env, a, rng);
      max_abs = std::max(max_abs, a.cwiseAbs().maxCoeff());
    }
    EXPECT_LE(max_abs, expected) << name;
    EXPECT_GT(max_abs, 0.9 * expected) << name;
  }
}

TEST(Disturbance, AddModeAddsTheSameDrawsReplaceModeWrites) {
  // Both modes consume the same random numbers: the added value is the replaced one.
  Rng r1(5), r2(5);
  int hits = 0;
  for (int t = 0; t < 2000; ++t) {
    Vec base = Vec::Constant(3, 0.25);
    Vec replaced = base, added = base;
    const int n1 = apply_disturbance(replaced, 0.5, r1, 0.2, DisturbanceMode::kReplace);
    const int n2 = apply_disturbance(added, 0.5, r2, 0.2, DisturbanceMode::kAdd);
    ASSERT_EQ(n1, n2);
    hits += n1;
    for (int i = 0; i < 3; ++i) {
      if (replaced[i] == base[i]) {
        EXPECT_EQ(added[i], base[i]);
      } else {
        EXPECT_DOUBLE_EQ(added[i], base[i] + replaced[i]);
        EXPECT_LE(std::abs(replaced[i]), 0.5);
      }
    }
  }
  EXPECT_GT(hits, 1000);
  EXPECT_EQ(disturbance_mode_from("add"), DisturbanceMode::kAdd);
  EXPECT_EQ(disturbance_mode_from("replace"), DisturbanceMode::kReplace);
  EXPECT_STREQ(to_string(DisturbanceMode::kAdd), "add");
  EXPECT_STREQ(to_string(DisturbanceMode::kReplace), "replace");
  try {
    disturbance_mode_from("multiply");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replace"), std::string::npos) << e.what();
  }
}

TEST(Disturbance, SameSeedSameDisturbance) {
  Rng r1(42), r2(42);
  for (int t = 0; t < 1000; ++t) {
    Vec a = Vec::Zero(4), b = Vec::Zero(4);
    apply_disturbance(a, 1.0, r1);
    apply_disturbance(b, 1.0, r2);
    ASSERT_EQ(a, b);
  }
}

}  // namespace
}  // namespace cubedagger::sim
