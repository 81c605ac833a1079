// Tests of core/src/trainer.cpp: gradients against central finite differences of an independent
// double-precision reference, behavioural cloning of a synthetic expert, and the controlled
// ensemble uncertainty.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "cubedagger/random.hpp"
#include "cubedagger/trainer.hpp"

extern "C" long cubedagger_test_malloc_count();  // defined in test_policy.cpp

namespace cubedagger {
namespace {

using MatD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using VecD = Eigen::VectorXd;

// ---- Reference forward pass and losses in double, written from the method's definitions. ----

struct RefNet {
  PolicyConfig c;
  std::vector<MatD> W;
  std::vector<VecD> b;
  VecD mean, inv_std;
  double slack = 1;
};

RefNet to_ref(const EnsemblePolicy& p) {
  RefNet r;
  r.c = p.config();
  for (const auto& l : p.layers()) {
    r.W.push_back(l.weight.cast<double>());
    r.b.push_back(l.bias.cast<double>());
  }
  r.mean = p.input_mean().cast<double>();
  r.inv_std = p.input_inv_std().cast<double>();
  r.slack = p.slack_domain();
  return r;
}

// Flat parameter j of the reference (order of EnsemblePolicy::layers(), weight then bias).
double& ref_param(RefNet& r, Eigen::Index j, int* layer = nullptr) {
  for (std::size_t l = 0; l < r.W.size(); ++l) {
    if (j < r.W[l].size()) {
      if (layer) *layer = int(l);
      return r.W[l].data()[j];
    }
    j -= r.W[l].size();
    if (j < r.b[l].size()) {
      if (layer) *layer = int(l);
      return r.b[l].data()[j];
    }
    j -= r.b[l].size();
  }
  throw std::out_of_range("parameter index");
}

double act(Activation a, double z) {
  switch (a) {
    case Activation::kRelu:
      return z > 0 ? z : 0;
    case Activation::kTanh:
      return std::tanh(z);
    case Activation::kElu:
      return z > 0 ? z : std::exp(z) - 1;
    case Activation::kSilu:
      return z / (1 + std::exp(-z));
  }
  return z;
}

struct RefOut {
  MatD mean, raw_log_scale;  // K x A
  VecD lambda, delta;
};

RefOut forward(const RefNet& r, const float* s) {
  const int H = int(r.c.hidden.size()), K = r.c.heads, A = r.c.action_dim;
  VecD x(r.c.state_dim);
  for (int i = 0; i < r.c.state_dim; ++i) x(i) = (double(s[i]) - r.mean(i)) * r.inv_std(i);
  for (int l = 0; l < H; ++l) {
    VecD z = r.W[std::size_t(l)] * x + r.b[std::size_t(l)];
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = act(r.c.activation, z(i));
    x = z;
  }
  const VecD o = r.W[std::size_t(H)] * x + r.b[std::size_t(H)];
  RefOut out;
  out.mean.resize(K, A);
  out.raw_log_scale.resize(K, A);
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < A; ++i) {
      out.mean(k, i) = o(k * A + i);
      out.raw_log_scale(k, i) = o(K * A + k * A + i);
    }
  out.lambda = r.W[std::size_t(H + 1)] * x + r.b[std::size_t(H + 1)];
  const VecD raw = r.W[std::size_t(H + 2)] * x + r.b[std::size_t(H + 2)];
  out.delta = r.slack / (1 + (-raw.array()).exp());
  return out;
}

// Quantities held constant in the losses (stop-gradients), taken at the base point.
struct Frozen {
  MatD lambda, e, c;  // B x A
};

struct RefLosses {
  double policy = 0;  // nll + constraint with lambda frozen
  double nll = 0, constraint = 0, lambda_loss = 0, delta_loss = 0;
};

double g_of(const RefOut& o, double a, int i, const LossConfig& lc) {
  double dev = -1;
  for (int k = 0; k < o.mean.rows(); ++k) dev = std::max(dev, std::abs(a - o.mean(k, i)));
  return std::log(dev / lc.sigma_bar + lc.eps);
}

RefLosses losses(const RefNet& r, const MatF& S, const MatF& A, const LossConfig& lc,
                 const Frozen* frozen, Frozen* freeze) {
  const int B = int(S.rows()), K = r.c.heads, Ad = r.c.action_dim;
  const double D = lc.domain(), e_bar = lc.e_bar_fraction * D;
  RefLosses L;
  if (freeze) {
    freeze->lambda.resize(B, Ad);
    freeze->e.resize(B, Ad);
    freeze->c.resize(B, Ad);
  }
  for (int s = 0; s < B; ++s) {
    const RefOut o = forward(r, S.row(s).data());
    for (int k = 0; k < K; ++k)
      for (int i = 0; i < Ad; ++i) {
        const double ls =
            std::clamp(o.raw_log_scale(k, i), double(r.c.log_scale_min), double(r.c.log_scale_max));
        const double zz = (A(s, i) - o.mean(k, i)) / std::exp(ls);
        // -ln N(a; mu, sigma)
        L.nll += ls + 0.5 * zz * zz + 0.5 * std::log(2 * M_PI);
      }
    if (!lc.controlled) continue;
    for (int i = 0; i < Ad; ++i) {
      const double g = g_of(o, A(s, i), i, lc);
      const double e = std::log(2 * lc.eps) + o.delta(i) - g;
      const double c = std::abs(e) > e_bar ? (e > 0 ? 1.0 : -1.0) : o.lambda(i);
      if (freeze) {
        freeze->lambda(s, i) = o.lambda(i);
        freeze->e(s, i) = e;
        freeze->c(s, i) = c;
      }
      const double lam0 = frozen ? frozen->lambda(s, i) : o.lambda(i);
      const double e0 = frozen ? frozen->e(s, i) : e;
      const double c0 = frozen ? frozen->c(s, i) : c;
      L.constraint += -lam0 * g;
      L.lambda_loss += -o.lambda(i) * e0;
      L.delta_loss += o.delta(i) * c0;
    }
  }
  L.nll /= B;
  L.constraint /= B;
  L.lambda_loss /= B;
  L.delta_loss /= B;
  L.policy = L.nll + L.constraint;
  return L;
}

struct Problem {
  EnsemblePolicy policy;
  MatF states, actions;
};

Problem small_problem(Activation a, std::uint64_t seed) {
  PolicyConfig c;
  c.state_dim = 3;
  c.action_dim = 2;
  c.heads = 3;
  c.hidden = {5, 4};
  c.activation = a;
  Problem p{EnsemblePolicy(c, seed), MatF(6, 3), MatF(6, 2)};
  Rng rng(seed + 100);
  for (Eigen::Index i = 0; i < p.states.size(); ++i) p.states.data()[i] = float(rng.normal());
  for (Eigen::Index i = 0; i < p.actions.size(); ++i)
    p.actions.data()[i] = float(rng.uniform(-1, 1));
  p.policy.set_input_normalization((VecF(3) << 0.1f, -0.2f, 0.3f).finished(),
                                   (VecF(3) << 1.5f, 0.8f, 1.2f).finished());
  auto& L = p.policy.layers();
  // Lambda away from zero so the constraint term matters; one log scale beyond the clamp.
  L[std::size_t(p.policy.lambda_layer())].bias << 0.7f, -0.4f;
  L[std::size_t(p.policy.delta_layer())].bias << 0.3f, -1.0f;
  L[std::size_t(p.policy.output_layer())].bias(c.heads * c.action_dim + 1) = 5.0f;
  return p;
}

void check_gradient(Activation a, bool controlled, int allowed_mismatches) {
  Problem p = small_problem(a, 7 + static_cast<std::uint64_t>(a));
  LossConfig lc;
  lc.controlled = controlled;
  lc.sigma_bar = 0.3;
  lc.eps = 1e-2;
  PolicyTrainer trainer(p.policy, OptimizerConfig::adaterm(), lc);
  VecF grad;
  const double loss = trainer.loss_and_gradient(p.states, p.actions, &grad);
  ASSERT_EQ(std::size_t(grad.size()), p.policy.parameter_count());

  RefNet ref = to_ref(p.policy);
  Frozen frozen;
  const RefLosses base = losses(ref, p.states, p.actions, lc, nullptr, &frozen);
  const TrainStats& st = trainer.last_stats();
  EXPECT_NEAR(loss, base.nll + base.constraint + base.lambda_loss + base.delta_loss,
              1e-4 * (1 + std::abs(loss)));
  EXPECT_NEAR(st.nll, base.nll, 1e-4 * (1 + std::abs(base.nll)));
  EXPECT_NEAR(st.constraint, base.constraint, 1e-4 * (1 + std::abs(base.constraint)));
  EXPECT_NEAR(st.lambda_loss, base.lambda_loss, 1e-4 * (1 + std::abs(base.lambda_loss)));
  EXPECT_NEAR(st.delta_loss, base.delta_loss, 1e-4 * (1 + std::abs(base.delta_loss)));
  EXPECT_EQ(st.samples, 6);

  const double h = 1e-4;
  const double scale = grad.cwiseAbs().maxCoeff();
  int mismatches = 0, checked = 0, nonzero = 0;
  const int H = int(p.policy.config().hidden.size());
  for (Eigen::Index j = 0; j < grad.size(); ++j) {
    int layer = 0;
    double& w = ref_param(ref, j, &layer);
    const double w0 = w;
    auto group_loss = [&]() {
      const RefLosses L = losses(ref, p.states, p.actions, lc, &frozen, nullptr);
      if (layer <= H) return L.policy;  // trunk and the K heads
      if (layer == H + 1) return L.lambda_loss;
      return L.delta_loss;
    };
    w = w0 + h;
    const double lp = group_loss();
    w = w0 - h;
    const double lm = group_loss();
    w = w0;
    const double fd = (lp - lm) / (2 * h);
    const double err = std::abs(double(grad(j)) - fd);
    ++checked;
    nonzero += std::abs(fd) > 1e-6;
    if (err > 1e-3 * std::abs(fd) + 2e-4 * scale + 1e-6) {
      ++mismatches;
      ADD_FAILURE_AT(__FILE__, __LINE__)
          << to_string(a) << (controlled ? " controlled" : "") << ": parameter " << j << " (layer "
          << layer << ") analytic " << grad(j) << " finite difference " << fd;
    }
  }
  EXPECT_EQ(checked, grad.size());
  EXPECT_GT(nonzero, checked / 2);
  EXPECT_LE(mismatches, allowed_mismatches);
}

TEST(TrainerGradient, MatchesFiniteDifferencesBC) {
  for (Activation a : {Activation::kTanh, Activation::kElu, Activation::kSilu})
    check_gradient(a, false, 0);
}

TEST(TrainerGradient, MatchesFiniteDifferencesControlled) {
  for (Activation a : {Activation::kTanh, Activation::kElu, Activation::kSilu})
    check_gradient(a, true, 0);
}

TEST(TrainerGradient, MatchesFiniteDifferencesRelu) {
  check_gradient(Activation::kRelu, false, 0);
  check_gradient(Activation::kRelu, true, 0);
}

TEST(TrainerGradient, LambdaAndDeltaHeadsGetNoGradientWithoutControl) {
  Problem p = small_problem(Activation::kTanh, 3);
  PolicyTrainer trainer(p.policy, OptimizerConfig::adaterm(), LossConfig{});
  VecF grad;
  trainer.loss_and_gradient(p.states, p.actions, &grad);
  const auto& L = p.policy.layers();
  Eigen::Index tail = 0;
  for (int l = p.policy.lambda_layer(); l <= p.policy.delta_layer(); ++l)
    tail += L[std::size_t(l)].weight.size() + L[std::size_t(l)].bias.size();
  EXPECT_EQ(grad.tail(tail).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(grad.head(grad.size() - tail).cwiseAbs().maxCoeff(), 0.0f);
}

// ---- Training behaviour on a synthetic expert. ----

// A smooth nonlinear expert of a 4-D state.
void expert(const float* s, float* a) {
  a[0] = std::sin(2.0f * s[0]) + 0.5f * s[1] * s[2];
  a[1] = 0.8f * std::tanh(s[3] - s[0]);
}

void make_data(int n, std::uint64_t seed, MatF& S, MatF& A) {
  Rng rng(seed);
  S.resize(n, 4);
  A.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 4; ++j) S(i, j) = float(rng.uniform(-1, 1));
    expert(S.row(i).data(), A.row(i).data());
  }
}

// Replays the whole dataset `epochs` times in random order, batch 50 (the paper's schedule).
void train(PolicyTrainer& t, const MatF& S, const MatF& A, int epochs, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<int> order(std::size_t(S.rows()));
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  MatF bs(50, S.cols()), ba(50, A.cols());
  for (int e = 0; e < epochs; ++e) {
    for (std::size_t i = order.size() - 1; i > 0; --i)
      std::swap(order[i], order[std::size_t(rng.below(i + 1))]);
    for (std::size_t b = 0; b + 50 <= order.size(); b += 50) {
      for (int r = 0; r < 50; ++r) {
        bs.row(r) = S.row(order[b + std::size_t(r)]);
        ba.row(r) = A.row(order[b + std::size_t(r)]);
      }
      const TrainStats st = t.update(bs, ba);
      ASSERT_TRUE(std::isfinite(st.nll));
    }
  }
}

TEST(TrainerBehaviour, CloningASmoothExpertReachesSmallError) {
  MatF S, A, St, At;
  make_data(1000, 1, S, A);
  make_data(300, 2, St, At);  // held-out states
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 3);
  PolicyTrainer t(p, OptimizerConfig::adaterm(), LossConfig{});
  auto error = [&]() {
    PolicyOutput o;
    double e = 0;
    for (int i = 0; i < St.rows(); ++i) {
      p.act(St.row(i).data(), o);
      for (int d = 0; d < 2; ++d) e += std::abs(double(o.mean.col(d).mean()) - At(i, d));
    }
    return e / (2.0 * double(St.rows()));
  };
  const double before = error();
  train(t, S, A, 60, 4);
  const double after = error();
  std::printf("BC held-out mean |a - mean_k mu_k|: %.4f before, %.4f after 60 epochs\n", before,
              after);
  EXPECT_GT(before, 0.2);
  EXPECT_LT(after, 0.05);
  EXPECT_EQ(t.optimizer().steps(), 60 * 20);
}

// Fraction of (training state, dimension) pairs whose largest deviation max_k |a_i - mu_ki|
// lies inside [eps sigma_bar, sigma_bar], i.e. ln(2 eps) <= ln(dev / sigma_bar + eps) <= ln(1 +
// eps).
double fraction_in_band(const EnsemblePolicy& p, const MatF& S, const MatF& A,
                        const LossConfig& lc) {
  PolicyOutput o;
  int inside = 0;
  for (int i = 0; i < S.rows(); ++i) {
    p.act(S.row(i).data(), o);
    for (int d = 0; d < A.cols(); ++d) {
      const float dev = (o.mean.col(d).array() - A(i, d)).abs().maxCoeff();
      inside += dev >= lc.eps * lc.sigma_bar && dev <= lc.sigma_bar;
    }
  }
  return double(inside) / double(S.rows() * A.cols());
}

// Mean over the states of the lambda and delta outputs.
void mean_multipliers(const EnsemblePolicy& p, const MatF& S, double& lambda, double& delta) {
  PolicyOutput o;
  lambda = delta = 0;
  for (int i = 0; i < S.rows(); ++i) {
    p.act(S.row(i).data(), o);
    lambda += o.lambda.mean();
    delta += o.delta.mean();
  }
  lambda /= double(S.rows());
  delta /= double(S.rows());
}

// An ensemble whose K heads are one and the same, and an expert that agrees with it to 1e-5:
// every largest deviation starts below the constraint's lower bound eps sigma_bar.
void collapsed_problem(EnsemblePolicy& p, MatF& S, MatF& A) {
  const PolicyConfig& c = p.config();
  auto& out = p.layers()[std::size_t(p.output_layer())];
  const int K = c.heads, Ad = c.action_dim;
  for (int part = 0; part < 2; ++part)
    for (int k = 1; k < K; ++k)
      for (int i = 0; i < Ad; ++i) {
        out.weight.row(part * K * Ad + k * Ad + i) = out.weight.row(part * K * Ad + i);
        out.bias(part * K * Ad + k * Ad + i) = out.bias(part * K * Ad + i);
      }
  MatF A0;
  make_data(500, 21, S, A0);
  A.resize(S.rows(), Ad);
  Rng rng(22);
  PolicyOutput o;
  for (int i = 0; i < S.rows(); ++i) {
    p.act(S.row(i).data(), o);
    for (int d = 0; d < Ad; ++d) A(i, d) = o.mean(0, d) + float(1e-5 * rng.normal());
  }
}

TEST(TrainerBehaviour, MultiplierSignFollowsTheConstraintError) {
  // Spread far above the band (sigma_bar tiny): lambda turns negative (pull the heads in) and
  // delta rises toward D. Collapsed ensemble (below the band): lambda turns positive (push the
  // heads apart) and delta falls toward 0. The multiplier group learns at the policy's rate here
  // so that a few epochs show the direction clearly.
  LossConfig tight;
  tight.controlled = true;
  tight.sigma_bar = 1e-3;
  tight.multiplier_lr_scale = 1.0;
  MatF S, A;
  make_data(500, 41, S, A);
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 42);
  PolicyTrainer t(p, OptimizerConfig::adaterm(), tight);
  double lambda0, delta0, lambda1, delta1;
  mean_multipliers(p, S, lambda0, delta0);
  train(t, S, A, 30, 43);
  mean_multipliers(p, S, lambda1, delta1);
  EXPECT_LT(lambda1, lambda0 - 0.05);
  EXPECT_LT(lambda1, 0.0);
  EXPECT_GT(delta1, delta0 + 0.1);
  EXPECT_GT(t.last_stats().violation, 0.5);
  EXPECT_GT(t.last_stats().g_mean, std::log1p(tight.eps));

  LossConfig loose;
  loose.controlled = true;
  loose.eps = 0.2;  // lower bound eps sigma_bar = 0.02, far above the 1e-5 disagreement
  loose.multiplier_lr_scale = 1.0;
  EnsemblePolicy q(PolicyConfig::simulation(4, 2), 44);
  MatF S2, A2;
  collapsed_problem(q, S2, A2);
  PolicyTrainer t2(q, OptimizerConfig::adaterm(), loose);
  mean_multipliers(q, S2, lambda0, delta0);
  train(t2, S2, A2, 30, 45);
  mean_multipliers(q, S2, lambda1, delta1);
  EXPECT_GT(lambda1, lambda0 + 0.05);
  EXPECT_GT(lambda1, 0.0);
  EXPECT_LT(delta1, delta0 - 0.05);
  // ... and the heads no longer agree exactly with the expert.
  EXPECT_GT(fraction_in_band(q, S2, A2, loose), 0.5);
}

// The setting where plain BC violates the band's upper bound on most training states: the smooth
// 4-D expert without label noise, 1000 states, the paper's schedule (batch 50, AdaTerm at lr 1e-3,
// LossConfig eps = 1e-3 and the slow multiplier, multiplier_lr_scale = 0.01) for 80 epochs, and
// sigma_bar = 0.04.
// After 80 epochs BC's heads are individually within 0.03-0.035 of the expert (median head) and
// their mean within 0.03, but the worst of the K = 10 heads is 0.055 away on average, so fewer
// than half of the (state, dimension) pairs have max_k |a_i - mu_ki| <= sigma_bar: the threshold
// sits just below BC's natural spread, which is where the constraint has work to do.
//
// What holds and is asserted: the controlled loss keeps more pairs inside the band than BC on
// every seed, by 0.025 or more on average (measured 0.068, 0.046, 0.094 for seeds 1, 3, 5), with
// the multiplier negative (pulling the worst head in) and the slack at the top of its range.
// What does not hold: the controlled share stays near one half (0.47-0.54), not "most" of the
// states; see docs/performance.md, "Training behaviour", for why.
TEST(TrainerBehaviour, ControlledLossKeepsMoreStatesInTheBandThanBC) {
  MatF S, A;
  make_data(1000, 5, S, A);
  LossConfig lc;
  lc.sigma_bar = 0.04;
  lc.multiplier_lr_scale = LossConfig::kSlowMultiplierLrScale;
  double margin_sum = 0;
  for (std::uint64_t seed : {1, 3, 5}) {
    double share[2] = {0, 0}, lambda = 0, delta = 0;
    for (int ctrl = 0; ctrl < 2; ++ctrl) {
      LossConfig l = lc;
      l.controlled = ctrl != 0;
      EnsemblePolicy p(PolicyConfig::simulation(4, 2), seed);
      PolicyTrainer t(p, OptimizerConfig::adaterm(), l);
      train(t, S, A, 80, 7);
      share[ctrl] = fraction_in_band(p, S, A, l);
      if (ctrl) mean_multipliers(p, S, lambda, delta);
    }
    std::printf(
        "seed %d: in band %.3f plain BC, %.3f controlled (lambda %.2f, delta %.2f / %.2f)\n",
        int(seed), share[0], share[1], lambda, delta, lc.domain());
    EXPECT_LT(share[0], 0.5) << "seed " << seed << ": BC no longer violates the band here";
    EXPECT_GT(share[1], share[0]) << "seed " << seed;
    EXPECT_LT(lambda, -1.0) << "seed " << seed;
    EXPECT_GT(delta, 0.9 * lc.domain()) << "seed " << seed;
    margin_sum += share[1] - share[0];
  }
  EXPECT_GT(margin_sum / 3, 0.025);
}

// ---- Interface behaviour. ----

TEST(Trainer, BadBatchesAreRefusedAndNonFiniteLossSkipsTheStep) {
  Problem p = small_problem(Activation::kTanh, 1);
  LossConfig lc;
  lc.controlled = true;
  PolicyTrainer t(p.policy, OptimizerConfig::adaterm(), lc);
  EXPECT_THROW(t.update(MatF(4, 2), MatF(4, 2)), std::invalid_argument);
  EXPECT_THROW(t.update(MatF(4, 3), MatF(3, 2)), std::invalid_argument);
  EXPECT_THROW(t.update(MatF(0, 3), MatF(0, 2)), std::invalid_argument);
  const VecF before = p.policy.parameters();
  MatF s = p.states;
  s(2, 1) = std::numeric_limits<float>::quiet_NaN();
  const TrainStats st = t.update(s, p.actions);
  EXPECT_FALSE(std::isfinite(st.nll));
  EXPECT_EQ(p.policy.parameters(), before);
  EXPECT_EQ(t.optimizer().steps(), 0);
  t.update(p.states, p.actions);
  EXPECT_EQ(t.optimizer().steps(), 1);
  EXPECT_NE(p.policy.parameters(), before);
}

// beta-NLL: each sample's NLL gradient is scaled by sigma^(2 beta). With every head's log scale
// the same constant c, beta = 1 multiplies the whole gradient by exp(2c); beta = 0 is the plain
// NLL, whose gradient the finite-difference checks above cover.
TEST(TrainerGradient, BetaNllScalesEachSamplesGradientBySigmaSquared) {
  Problem p = small_problem(Activation::kTanh, 3);
  auto& out = p.policy.layers()[std::size_t(p.policy.output_layer())];
  const Eigen::Index KA = out.weight.rows() / 2;
  const float c = -1.3f;
  out.weight.bottomRows(KA).setZero();
  out.bias.tail(KA).setConstant(c);
  VecF g0, g1;
  LossConfig plain;
  PolicyTrainer t0(p.policy, OptimizerConfig::adaterm(), plain);
  const double loss0 = t0.loss_and_gradient(p.states, p.actions, &g0);
  LossConfig beta = plain;
  beta.nll_beta = 1.0;
  PolicyTrainer t1(p.policy, OptimizerConfig::adaterm(), beta);
  const double loss1 = t1.loss_and_gradient(p.states, p.actions, &g1);
  EXPECT_EQ(loss0, loss1);  // the loss reported is the NLL either way
  ASSERT_EQ(g0.size(), g1.size());
  const float scale = std::exp(2.0f * c);
  EXPECT_GT(g0.cwiseAbs().maxCoeff(), 1e-3f);
  EXPECT_LT((g1 - scale * g0).cwiseAbs().maxCoeff(), 1e-5f * g0.cwiseAbs().maxCoeff());
  beta.nll_beta = 1.5;
  EXPECT_THROW(PolicyTrainer(p.policy, OptimizerConfig::adaterm(), beta), std::invalid_argument);
}

TEST(Trainer, InvalidLossConfigurationsAreRefused) {
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 1);
  LossConfig lc;
  lc.sigma_bar = 0;
  EXPECT_THROW(PolicyTrainer(p, OptimizerConfig::adaterm(), lc), std::invalid_argument);
  lc = LossConfig{};
  lc.eps = 0.7;
  EXPECT_THROW(PolicyTrainer(p, OptimizerConfig::adaterm(), lc), std::invalid_argument);
  EnsemblePolicy empty;
  EXPECT_THROW(PolicyTrainer(empty, OptimizerConfig::adaterm(), LossConfig{}),
               std::invalid_argument);
}

TEST(Trainer, DomainAndSlackSquashing) {
  LossConfig lc;
  lc.eps = 1e-3;
  EXPECT_NEAR(lc.domain(), std::log(1.001) - std::log(0.002), 1e-12);
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 1);
  PolicyTrainer t(p, OptimizerConfig::adaterm(), lc);
  EXPECT_FLOAT_EQ(p.slack_domain(), float(lc.domain()));
}

TEST(Trainer, UpdatesAreDeterministicAndAllocationFree) {
  MatF S, A;
  make_data(100, 9, S, A);
  LossConfig lc;
  lc.controlled = true;
  EnsemblePolicy p1(PolicyConfig::simulation(4, 2), 2), p2(PolicyConfig::simulation(4, 2), 2);
  PolicyTrainer t1(p1, OptimizerConfig::adaterm(), lc), t2(p2, OptimizerConfig::adaterm(), lc);
  const MatF bs = S.topRows(50), ba = A.topRows(50);
  t1.update(bs, ba);
  t2.update(bs, ba);
  const long before = cubedagger_test_malloc_count();
  for (int i = 0; i < 5; ++i) t1.update(bs, ba);
  EXPECT_EQ(cubedagger_test_malloc_count() - before, 0);
  for (int i = 0; i < 5; ++i) t2.update(bs, ba);
  EXPECT_TRUE(p1.same_parameters(p2));
  EXPECT_EQ(t1.optimizer().state(), t2.optimizer().state());
}

TEST(Trainer, BatchSizeMayChangeAndAdamWorksToo) {
  MatF S, A;
  make_data(120, 4, S, A);
  LossConfig lc;
  lc.controlled = true;
  for (const OptimizerConfig& oc : {OptimizerConfig::adaterm(), OptimizerConfig::adam()}) {
    EnsemblePolicy p(PolicyConfig::simulation(4, 2), 8);
    PolicyTrainer t(p, oc, lc);
    for (int rows : {50, 7, 50, 1}) {
      const TrainStats st = t.update(S.topRows(rows), A.topRows(rows));
      EXPECT_EQ(st.samples, rows);
      EXPECT_TRUE(std::isfinite(st.nll + st.constraint + st.lambda_loss + st.delta_loss));
    }
    EXPECT_EQ(t.optimizer().steps(), 4);
    EXPECT_EQ(t.optimizer().config().kind, oc.kind);
  }
}

TEST(Trainer, OptimizerStateOfBothGroupsRoundTrips) {
  MatF S, A;
  make_data(100, 6, S, A);
  LossConfig lc;
  lc.controlled = true;
  EnsemblePolicy p1(PolicyConfig::simulation(4, 2), 3);
  PolicyTrainer t1(p1, OptimizerConfig::adaterm(), lc);
  for (int i = 0; i < 4; ++i) t1.update(S.topRows(50), A.topRows(50));
  EnsemblePolicy p2 = p1;
  PolicyTrainer t2(p2, OptimizerConfig::adaterm(), lc);
  t2.optimizer().set_state(t1.optimizer().state());
  for (int i = 0; i < 3; ++i) {
    t1.update(S.bottomRows(50), A.bottomRows(50));
    t2.update(S.bottomRows(50), A.bottomRows(50));
  }
  EXPECT_TRUE(p1.same_parameters(p2));
  // A bare optimiser's state is not a trainer's.
  auto bare = make_optimizer(OptimizerConfig::adaterm());
  EXPECT_THROW(t2.optimizer().set_state(bare->state()), std::runtime_error);
}

TEST(Trainer, MultiplierHeadsLearnAtTheirOwnRate) {
  MatF S, A;
  make_data(50, 7, S, A);
  auto lambda_change = [&](double scale) {
    LossConfig lc;
    lc.controlled = true;
    lc.multiplier_lr_scale = scale;
    EnsemblePolicy p(PolicyConfig::simulation(4, 2), 9);
    const VecF before = p.layers()[std::size_t(p.lambda_layer())].bias;
    PolicyTrainer t(p, OptimizerConfig::adam(1e-3), lc);
    for (int i = 0; i < 5; ++i) t.update(S, A);
    return (p.layers()[std::size_t(p.lambda_layer())].bias - before).cwiseAbs().maxCoeff();
  };
  const float fast = lambda_change(1.0), slow = lambda_change(0.01);
  EXPECT_GT(fast, 0.0f);
  EXPECT_NEAR(slow / fast, 0.01f, 0.002f);
}

TEST(Trainer, TrainsAfterThePolicyIsReassigned) {
  // The engine restores a snapshot by assignment; the trainer must keep updating that policy.
  MatF S, A;
  make_data(50, 3, S, A);
  EnsemblePolicy p(PolicyConfig::simulation(4, 2), 2);
  PolicyTrainer t(p, OptimizerConfig::adaterm(), LossConfig{});
  t.update(S, A);
  const EnsemblePolicy snapshot = p;
  t.update(S, A);
  p = snapshot;
  EXPECT_TRUE(p.same_parameters(snapshot));
  t.update(S, A);
  EXPECT_FALSE(p.same_parameters(snapshot));
}

}  // namespace
}  // namespace cubedagger
