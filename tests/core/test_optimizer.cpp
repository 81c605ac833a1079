// Tests of core/src/optimizer.cpp: AdaTerm and Adam against steps computed by hand.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "cubedagger/optimizer.hpp"

namespace cubedagger {
namespace {

std::vector<ParamView> one_tensor(std::vector<float>& theta, const std::vector<float>& grad) {
  return {ParamView{theta.data(), grad.data(), Eigen::Index(theta.size())}};
}

TEST(AdaTerm, DefaultsAreThePapers) {
  const OptimizerConfig c = OptimizerConfig::adaterm();
  EXPECT_EQ(c.kind, OptimizerKind::kAdaTerm);
  EXPECT_DOUBLE_EQ(c.lr, 1e-3);
  EXPECT_DOUBLE_EQ(c.beta1, 0.9);
  EXPECT_DOUBLE_EQ(c.beta2, 0.9);
  EXPECT_DOUBLE_EQ(c.eps, 1e-5);
  EXPECT_DOUBLE_EQ(c.k_dof, 1.0);
  EXPECT_DOUBLE_EQ(c.beta_dof, 0.9);
}

// One AdaTerm step on a 2-element tensor from a restored state, worked out by hand:
//   theta = (1, -2), m = (0.1, -0.2), v = (0.04, 0.09), nu = 2.5, t = 0, g = (0.3, -0.1)
//   d     = (g - m)^2 = (0.04, 0.01)
//   D     = mean(d / v) = (1 + 1/9) / 2 = 0.5555556
//   w     = (nu + 1) / (nu + D) = 3.5 / 3.0555556 = 1.1454545
//   tau   = w nu / (nu + 1) = 0.8181818;  tau1 = tau2 = 0.08181818
//   d2    = d + max((d - D v) / nu, eps^2) = (0.04 + 0.0071111, 0.01 + 1e-10)
//   w_nu  = w - ln w = 1.0096530;  W = max(1.4 - ln 1.4, -ln FLT_MIN) = 87.336545
//   tau_nu = w_nu / W * 0.1 = 0.0011560487
//   nu_t  = ((4.5 / 3.5) + 2.5) / w_nu * (1 - 1 / 2.5) + 1 + 1e-5 = 3.2497221
//   m     = (1 - tau1) m + tau1 g = (0.11636364, -0.19181818)
//   v     = (1 - tau2) v + tau2 d2 = (0.040581818, 0.083454545)
//   nu    = (1 - tau_nu) 2.5 + tau_nu nu_t = 2.5008667
//   theta = theta - 1e-3 (m / 0.1) / sqrt(v / 0.1) = (0.99817337, -1.99790026)
TEST(AdaTerm, StepMatchesTheHandComputation) {
  auto opt = make_optimizer(OptimizerConfig::adaterm());
  opt->set_state({1.0, 0.0, 1.0, 2.0, 2.5, 0.1, -0.2, 0.04, 0.09});
  std::vector<float> theta{1.0f, -2.0f};
  const std::vector<float> g{0.3f, -0.1f};
  opt->step(one_tensor(theta, g));
  EXPECT_NEAR(theta[0], 0.99817337, 2e-6);
  EXPECT_NEAR(theta[1], -1.99790026, 2e-6);
  const std::vector<double> s = opt->state();
  ASSERT_EQ(s.size(), 9u);
  EXPECT_EQ(s[1], 1.0);  // t
  EXPECT_NEAR(s[4], 2.5008667, 1e-6);
  EXPECT_NEAR(s[5], 0.11636364, 1e-6);
  EXPECT_NEAR(s[6], -0.19181818, 1e-6);
  EXPECT_NEAR(s[7], 0.040581818, 1e-7);
  EXPECT_NEAR(s[8], 0.083454545, 1e-7);
}

// Several steps from the fresh state against the same formulas written out in double, element
// by element (m = 0, v = eps^2, nu = k_dof + eps at the start).
TEST(AdaTerm, FreshStepsMatchTheFormulasWrittenOut) {
  const OptimizerConfig c = OptimizerConfig::adaterm(0.01);
  auto opt = make_optimizer(c);
  std::vector<float> theta{0.5f, -0.25f, 2.0f};
  const std::vector<std::vector<float>> grads{
      {0.2f, -0.4f, 1.0f}, {0.1f, -0.3f, 0.9f}, {-5.0f, 0.1f, 0.8f}, {0.05f, -0.2f, 0.7f}};
  double th[3] = {0.5, -0.25, 2.0}, m[3] = {0, 0, 0};
  double v[3] = {c.eps * c.eps, c.eps * c.eps, c.eps * c.eps};
  double nu = c.k_dof + c.eps;
  for (std::size_t t = 1; t <= grads.size(); ++t) {
    const auto& g = grads[t - 1];
    opt->step(one_tensor(theta, g));
    double d[3], D = 0;
    for (int i = 0; i < 3; ++i) {
      d[i] = (g[i] - m[i]) * (g[i] - m[i]);
      D += d[i] / v[i] / 3.0;
    }
    const double w = (nu + 1) / (nu + D);
    const double tau = w * nu / (nu + 1);
    const double w_nu = w - std::log(w);
    const double W = std::max((nu + 1) / nu - std::log((nu + 1) / nu), -std::log(double(FLT_MIN)));
    const double tau_nu = w_nu / W * (1 - c.beta_dof);
    const double nu_target =
        ((nu + 2) / (nu + 1) + nu) / w_nu * (1 - c.k_dof / nu) + c.k_dof + c.eps;
    for (int i = 0; i < 3; ++i) {
      const double d2 = d[i] + std::max((d[i] - D * v[i]) / nu, c.eps * c.eps);
      m[i] = (1 - tau * (1 - c.beta1)) * m[i] + tau * (1 - c.beta1) * g[i];
      v[i] = (1 - tau * (1 - c.beta2)) * v[i] + tau * (1 - c.beta2) * d2;
      th[i] -=
          c.lr * (m[i] / (1 - std::pow(c.beta1, t))) / std::sqrt(v[i] / (1 - std::pow(c.beta2, t)));
    }
    nu = (1 - tau_nu) * nu + tau_nu * nu_target;
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(theta[std::size_t(i)], th[i], 1e-5 * (1 + std::abs(th[i]))) << "step " << t;
    EXPECT_NEAR(opt->state()[4], nu, 1e-9 * nu) << "step " << t;
  }
  EXPECT_EQ(opt->steps(), 4);
}

TEST(AdaTerm, AnOutlierGradientMovesItLessThanAdam) {
  // After a run of consistent gradients, one huge gradient: AdaTerm down-weights it.
  OptimizerConfig adam_cfg = OptimizerConfig::adam(0.01);
  adam_cfg.beta2 = 0.9;
  auto at = make_optimizer(OptimizerConfig::adaterm(0.01));
  auto ad = make_optimizer(adam_cfg);
  std::vector<float> a{0.0f}, b{0.0f};
  std::vector<float> g{1.0f};
  for (int i = 0; i < 50; ++i) {
    g[0] = 1.0f + 0.1f * float(i % 3);
    at->step(one_tensor(a, g));
    ad->step(one_tensor(b, g));
  }
  const float a0 = a[0], b0 = b[0];
  g[0] = -1000.0f;
  at->step(one_tensor(a, g));
  ad->step(one_tensor(b, g));
  // Adam reverses direction; AdaTerm keeps descending along the consistent gradient.
  EXPECT_GT(b[0], b0);
  EXPECT_LT(a[0], a0);
}

// Adam by hand: theta = (1, -2), lr 1e-3, beta (0.9, 0.999), eps 1e-8.
//   step 1, g = (0.5, -1): m = (0.05, -0.1), v = (0.00025, 0.001); m^ = g, v^ = g^2
//           theta -= 1e-3 g / (|g| + 1e-8) -> (0.999, -1.999)
//   step 2, g = (0.1, 0.2): m = (0.055, -0.07), v = (0.00025975, 0.001039)
//           m^ = m / 0.19, v^ = v / 0.001999 -> theta = (0.99819696, -1.99848897)
TEST(Adam, StepsMatchTheHandComputation) {
  auto opt = make_optimizer(OptimizerConfig::adam());
  std::vector<float> theta{1.0f, -2.0f};
  std::vector<float> g{0.5f, -1.0f};
  opt->step(one_tensor(theta, g));
  EXPECT_NEAR(theta[0], 0.999, 1e-6);
  EXPECT_NEAR(theta[1], -1.999, 1e-6);
  g = {0.1f, 0.2f};
  opt->step(one_tensor(theta, g));
  EXPECT_NEAR(theta[0], 0.99819696, 1e-6);
  EXPECT_NEAR(theta[1], -1.99848897, 1e-6);
  const auto s = opt->state();
  ASSERT_EQ(s.size(), 9u);
  EXPECT_EQ(s[0], 2.0);  // Adam's tag
  EXPECT_NEAR(s[5], 0.055, 1e-7);
  EXPECT_NEAR(s[8], 0.001039, 1e-7);
}

TEST(Optimizer, BothMinimiseAQuadratic) {
  for (const OptimizerConfig& c : {OptimizerConfig::adaterm(0.05), OptimizerConfig::adam(0.05)}) {
    auto opt = make_optimizer(c);
    std::vector<float> theta{3.0f, -1.0f, 0.5f}, g(3);
    const float target[3] = {-1.0f, 2.0f, 0.25f};
    for (int it = 0; it < 1500; ++it) {
      for (int i = 0; i < 3; ++i) g[std::size_t(i)] = 2.0f * (theta[std::size_t(i)] - target[i]);
      opt->step(one_tensor(theta, g));
    }
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(theta[std::size_t(i)], target[i], 0.05) << to_string(c.kind);
  }
}

TEST(Optimizer, StateRoundTripContinuesIdentically) {
  for (const OptimizerConfig& c : {OptimizerConfig::adaterm(), OptimizerConfig::adam()}) {
    auto a = make_optimizer(c), b = make_optimizer(c);
    std::vector<float> p1{0.1f, 0.2f, 0.3f}, q1{-1.0f, 0.5f};
    std::vector<float> g1{0.3f, -0.2f, 0.1f}, h1{0.05f, 0.4f};
    auto views = [&](std::vector<float>& p, std::vector<float>& q) {
      return std::vector<ParamView>{{p.data(), g1.data(), 3}, {q.data(), h1.data(), 2}};
    };
    for (int i = 0; i < 5; ++i) {
      g1[0] = 0.3f + 0.1f * float(i);
      a->step(views(p1, q1));
    }
    std::vector<float> p2 = p1, q2 = q1;
    b->set_state(a->state());
    EXPECT_EQ(b->steps(), 5);
    for (int i = 0; i < 3; ++i) {
      a->step(views(p1, q1));
      b->step(views(p2, q2));
    }
    EXPECT_EQ(p1, p2);
    EXPECT_EQ(q1, q2);
    EXPECT_EQ(a->state(), b->state());
  }
}

TEST(Optimizer, BadStatesAreRefused) {
  auto at = make_optimizer(OptimizerConfig::adaterm());
  auto ad = make_optimizer(OptimizerConfig::adam());
  std::vector<float> p{1.0f, 2.0f}, g{0.1f, 0.1f};
  ad->step(one_tensor(p, g));
  const auto adam_state = ad->state();
  // Another optimiser's state.
  EXPECT_THROW(at->set_state(adam_state), std::runtime_error);
  // Truncated and over-long states.
  auto cut = adam_state;
  cut.pop_back();
  EXPECT_THROW(ad->set_state(cut), std::runtime_error);
  auto longer = adam_state;
  longer.push_back(0.0);
  EXPECT_THROW(ad->set_state(longer), std::runtime_error);
  EXPECT_THROW(ad->set_state({2.0}), std::runtime_error);
  // A state for another parameter list is refused at the next step, naming the mismatch.
  ad->set_state(adam_state);
  std::vector<float> p3{1.0f, 2.0f, 3.0f}, g3{0.1f, 0.1f, 0.1f};
  try {
    ad->step(one_tensor(p3, g3));
    FAIL() << "expected a refusal";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("3 values"), std::string::npos) << e.what();
  }
  // An empty state is a fresh optimiser.
  ad->set_state({});
  EXPECT_EQ(ad->steps(), 0);
  ad->step(one_tensor(p3, g3));
  EXPECT_EQ(ad->steps(), 1);
}

TEST(Optimizer, NamesAndInvalidConfigurations) {
  EXPECT_EQ(optimizer_from_string("AdaTerm"), OptimizerKind::kAdaTerm);
  EXPECT_EQ(optimizer_from_string("adam"), OptimizerKind::kAdam);
  EXPECT_THROW(optimizer_from_string("sgd"), std::invalid_argument);
  OptimizerConfig c = OptimizerConfig::adaterm();
  c.beta1 = 1.0;
  EXPECT_THROW(make_optimizer(c), std::invalid_argument);
  c = OptimizerConfig::adaterm();
  c.lr = -1;
  EXPECT_THROW(make_optimizer(c), std::invalid_argument);
  c = OptimizerConfig::adaterm();
  c.k_dof = 0;
  EXPECT_THROW(make_optimizer(c), std::invalid_argument);
}

TEST(AdaTerm, InfiniteDegreesOfFreedomIsAdamLike) {
  // k_dof = inf: tau1 = 1 - beta1, tau2 = 1 - beta2, d2 = (g - m)^2 + eps^2, nu unchanged.
  OptimizerConfig c = OptimizerConfig::adaterm(0.01);
  c.k_dof = std::numeric_limits<double>::infinity();
  auto opt = make_optimizer(c);
  std::vector<float> theta{1.0f};
  std::vector<float> g{0.5f};
  opt->step(one_tensor(theta, g));
  // m = 0.05, d2 = 0.25 + 1e-10, v = 0.9e-10 + 0.1 d2; m^ = 0.5, v^ = v / 0.1
  const double v = 0.9 * 1e-10 + 0.1 * (0.25 + 1e-10);
  EXPECT_NEAR(theta[0], 1.0 - 0.01 * 0.5 / std::sqrt(v / 0.1), 1e-6);
}

// The faithful start: v = eps^2 makes the first gradients look like outliers, tau ~ 0 and the
// step tiny. The adaptive bias correction (the reference code's adabias_corr) divides by the taus
// actually taken, so the first step is a sizeable fraction of lr (here 0.3 lr: eps^2 / tau2 still
// weighs in the corrected second moment).
TEST(AdaTerm, AdaptiveBiasCorrectionTakesFullFirstSteps) {
  OptimizerConfig step = OptimizerConfig::adaterm(1e-3);
  OptimizerConfig adaptive = step;
  adaptive.bias_correction = BiasCorrection::kAdaptive;
  EXPECT_EQ(OptimizerConfig::adaterm().bias_correction, BiasCorrection::kStep);
  std::vector<float> g(100, 0.5f);
  std::vector<float> a(100, 0.0f), b(100, 0.0f);
  auto oa = make_optimizer(step), ob = make_optimizer(adaptive);
  oa->step(one_tensor(a, g));
  ob->step(one_tensor(b, g));
  EXPECT_LT(std::abs(a[0]), 1e-6);
  EXPECT_LT(b[0], -2e-4);
  for (int i = 0; i < 20; ++i) {
    oa->step(one_tensor(a, g));
    ob->step(one_tensor(b, g));
  }
  EXPECT_LT(std::abs(a[0]), 0.2 * std::abs(b[0]));
  // The state keeps the accumulated corrections and is refused by the other correction.
  auto oc = make_optimizer(adaptive);
  oc->set_state(ob->state());
  std::vector<float> c = b;
  ob->step(one_tensor(b, g));
  oc->step(one_tensor(c, g));
  EXPECT_EQ(b, c);
  auto od = make_optimizer(step);
  EXPECT_THROW(od->set_state(ob->state()), std::runtime_error);
  EXPECT_EQ(bias_correction_from_string("adaptive"), BiasCorrection::kAdaptive);
  EXPECT_EQ(std::string(to_string(BiasCorrection::kStep)), "step");
  EXPECT_THROW(bias_correction_from_string("adam"), std::invalid_argument);
}

}  // namespace
}  // namespace cubedagger
