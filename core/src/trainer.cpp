#include "cubedagger/trainer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cubedagger {

double LossConfig::domain() const { return std::log1p(eps) - std::log(2.0 * eps); }

namespace {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 ln(2 pi)

// Elementwise activation and its derivative (from the pre-activation z and the output a).
template <class Z, class Out>
void activate(Activation act, const Z& z, Out& a) {
  switch (act) {
    case Activation::kRelu:
      a = z.array().max(0.0f);
      break;
    case Activation::kTanh:
      a = z.array().tanh();
      break;
    case Activation::kElu:
      a = (z.array() > 0.0f).select(z.array(), z.array().exp() - 1.0f);
      break;
    case Activation::kSilu:
      a = z.array() / (1.0f + (-z.array()).exp());
      break;
  }
}

// d <- d * f'(z), with a = f(z).
template <class Z, class A, class D>
void backprop_activation(Activation act, const Z& z, const A& a, D& d) {
  switch (act) {
    case Activation::kRelu:
      d = (z.array() > 0.0f).select(d.array(), 0.0f);
      break;
    case Activation::kTanh:
      d.array() *= 1.0f - a.array().square();
      break;
    case Activation::kElu:
      d.array() *= (z.array() > 0.0f).select(1.0f, a.array() + 1.0f);
      break;
    case Activation::kSilu: {
      // f'(z) = s (1 + z (1 - s)), s = sigmoid(z)
      d.array() *= (1.0f + z.array() - a.array()) / (1.0f + (-z.array()).exp());
      break;
    }
  }
}

/// The optimiser of a trainer: one optimiser for the policy group (trunk and K heads) and one for
/// the multiplier group (lambda and delta heads) with the learning rate scaled by
/// LossConfig::multiplier_lr_scale. State: [3, size of the policy group's state, that state,
/// the multiplier group's state].
class GroupedOptimizer final : public Optimizer {
 public:
  GroupedOptimizer(const OptimizerConfig& c, double multiplier_lr_scale, std::size_t split)
      : policy_(make_optimizer(c)), split_(split) {
    OptimizerConfig m = c;
    m.lr = c.lr * multiplier_lr_scale;
    multiplier_ = make_optimizer(m);
  }
  void step(const std::vector<ParamView>& params) override {
    if (params.size() < split_)
      throw std::logic_error("grouped optimiser: fewer tensors than the policy group holds");
    first_.assign(params.begin(), params.begin() + std::ptrdiff_t(split_));
    second_.assign(params.begin() + std::ptrdiff_t(split_), params.end());
    policy_->step(first_);
    multiplier_->step(second_);
  }
  std::int64_t steps() const override { return policy_->steps(); }
  std::vector<double> state() const override {
    const std::vector<double> a = policy_->state(), b = multiplier_->state();
    std::vector<double> s;
    s.reserve(2 + a.size() + b.size());
    s.push_back(3.0);
    s.push_back(double(a.size()));
    s.insert(s.end(), a.begin(), a.end());
    s.insert(s.end(), b.begin(), b.end());
    return s;
  }
  void set_state(const std::vector<double>& s) override {
    if (s.empty()) {
      policy_->set_state({});
      multiplier_->set_state({});
      return;
    }
    if (s.size() < 2 || s[0] != 3.0 || !(s[1] >= 0) || s[1] > double(s.size() - 2))
      throw std::runtime_error(
          "cannot restore the optimiser state: it was not written by a policy trainer (or by an "
          "older release); train from a fresh optimiser (drop the saved state) instead");
    const auto n = static_cast<std::ptrdiff_t>(s[1]);
    policy_->set_state(std::vector<double>(s.begin() + 2, s.begin() + 2 + n));
    multiplier_->set_state(std::vector<double>(s.begin() + 2 + n, s.end()));
  }
  const OptimizerConfig& config() const override { return policy_->config(); }

 private:
  std::unique_ptr<Optimizer> policy_, multiplier_;
  std::size_t split_;
  std::vector<ParamView> first_, second_;
};

}  // namespace

/// Batch buffers, sized for the last batch size seen: an update at a steady batch size allocates
/// nothing.
struct PolicyTrainer::Impl {
  int batch = -1;
  MatF x;                            // B x S normalised states
  std::vector<MatF> z, a;            // per hidden layer: pre-activations and features, B x n_l
  MatF out;                          // B x 2KA
  MatF heads;                        // B x 2A: lambda | delta_raw
  MatF d_out;                        // B x 2KA
  MatF d_heads;                      // B x 2A
  std::vector<MatF> d_a;             // per hidden layer, B x n_l
  VecF grad;                         // flat gradient, order of EnsemblePolicy::layers()
  std::vector<Eigen::Index> offset;  // start of each layer's weight in grad
  std::vector<ParamView> views;
  MatF head_w;  // 2A x n_H: lambda and delta head weights stacked
  TrainStats stats;

  void forward(const EnsemblePolicy& p, const MatF& states, bool controlled);
  /// The losses and their gradients with respect to the head outputs (mean over the batch), into
  /// d_out, d_heads and stats; returns the total loss.
  double losses(const EnsemblePolicy& p, const LossConfig& loss, const MatF& actions);
  void backward(const EnsemblePolicy& p, bool controlled);

  void resize(const EnsemblePolicy& p, int B) {
    const PolicyConfig& c = p.config();
    const int H = static_cast<int>(c.hidden.size());
    const int KA = c.heads * c.action_dim;
    if (batch == B) return;
    batch = B;
    x.resize(B, c.state_dim);
    z.resize(static_cast<std::size_t>(H));
    a.resize(static_cast<std::size_t>(H));
    d_a.resize(static_cast<std::size_t>(H));
    for (int l = 0; l < H; ++l) {
      const int n = c.hidden[static_cast<std::size_t>(l)];
      z[static_cast<std::size_t>(l)].resize(B, n);
      a[static_cast<std::size_t>(l)].resize(B, n);
      d_a[static_cast<std::size_t>(l)].resize(B, n);
    }
    out.resize(B, 2 * KA);
    d_out.resize(B, 2 * KA);
    heads.resize(B, 2 * c.action_dim);
    d_heads.resize(B, 2 * c.action_dim);
  }
};

PolicyTrainer::PolicyTrainer(EnsemblePolicy& policy, const OptimizerConfig& opt,
                             const LossConfig& loss)
    : policy_(policy), loss_(loss), impl_(std::make_unique<Impl>()) {
  if (policy_.layers().empty())
    throw std::invalid_argument(
        "PolicyTrainer needs a constructed policy (EnsemblePolicy(config, seed)), not an empty "
        "one");
  if (!(loss_.sigma_bar > 0) || !std::isfinite(loss_.sigma_bar))
    throw std::invalid_argument("sigma_bar must be finite and > 0 (got " +
                                std::to_string(loss_.sigma_bar) + ")");
  if (!(loss_.eps > 0 && loss_.eps < 0.5))
    throw std::invalid_argument("eps of the uncertainty constraint must lie in (0, 0.5) (got " +
                                std::to_string(loss_.eps) + ") so that ln(2 eps) < ln(1 + eps)");
  if (!(loss_.multiplier_lr_scale > 0) || !std::isfinite(loss_.multiplier_lr_scale))
    throw std::invalid_argument("multiplier_lr_scale must be finite and > 0 (got " +
                                std::to_string(loss_.multiplier_lr_scale) + ")");
  if (!(loss_.nll_beta >= 0 && loss_.nll_beta <= 1))
    throw std::invalid_argument("nll_beta must be in [0, 1] (got " +
                                std::to_string(loss_.nll_beta) + ")");
  if (!(loss_.e_bar_fraction >= 0 && loss_.e_bar_fraction <= 1))
    throw std::invalid_argument("e_bar_fraction must lie in [0, 1] (got " +
                                std::to_string(loss_.e_bar_fraction) + ")");
  optimizer_ = std::make_unique<GroupedOptimizer>(
      opt, loss_.multiplier_lr_scale, 2 * static_cast<std::size_t>(policy_.output_layer() + 1));
  // The delta head squashes into [0, D]: the policy must use this loss's D.
  policy_.set_slack_domain(static_cast<float>(loss_.domain()));

  Impl& m = *impl_;
  auto& layers = policy_.layers();
  m.grad.setZero(static_cast<Eigen::Index>(policy_.parameter_count()));
  Eigen::Index o = 0;
  for (auto& l : layers) {
    m.offset.push_back(o);
    m.views.push_back({l.weight.data(), m.grad.data() + o, l.weight.size()});
    o += l.weight.size();
    m.views.push_back({l.bias.data(), m.grad.data() + o, l.bias.size()});
    o += l.bias.size();
  }
}

PolicyTrainer::~PolicyTrainer() = default;

const TrainStats& PolicyTrainer::last_stats() const { return impl_->stats; }

namespace {

void check_batch(const PolicyConfig& c, const MatF& states, const MatF& actions) {
  const int S = c.state_dim, A = c.action_dim;
  if (states.rows() == 0) throw std::invalid_argument("training batch is empty");
  if (states.cols() != S || actions.cols() != A || actions.rows() != states.rows())
    throw std::invalid_argument("training batch is " + std::to_string(states.rows()) + " x " +
                                std::to_string(states.cols()) + " states and " +
                                std::to_string(actions.rows()) + " x " +
                                std::to_string(actions.cols()) + " actions; the policy needs B x " +
                                std::to_string(S) + " and B x " + std::to_string(A));
}

/// Sums of one batch's losses, over its samples in order.
struct LossSums {
  double nll = 0, constraint = 0, lambda_loss = 0, delta_loss = 0, g_sum = 0;
  std::int64_t violations = 0;
};

/// The constants of the loss for one batch.
struct LossTerms {
  double inv_b;
  float inv_bf;
  float ls_min, ls_max;
  double sigma_bar, eps;
  float beta;
  double Dm, e_bar;
  double g_lo, g_hi;

  LossTerms(const PolicyConfig& c, const LossConfig& loss, int B)
      : inv_b(1.0 / B),
        inv_bf(static_cast<float>(inv_b)),
        ls_min(c.log_scale_min),
        ls_max(c.log_scale_max),
        sigma_bar(loss.sigma_bar),
        eps(loss.eps),
        beta(static_cast<float>(loss.nll_beta)),
        Dm(loss.domain()),
        e_bar(loss.e_bar_fraction * Dm),
        g_lo(std::log(2.0 * eps)),
        g_hi(std::log1p(eps)) {}
};

/// One sample's Gaussian negative log-likelihood over its K heads: o and d hold the 2KA head
/// outputs and their gradient.
void nll_row(const LossTerms& t, int KA, int A, const float* o, const float* act, float* d,
             LossSums& sums) {
  for (int j = 0; j < KA; ++j) {
    const float a_i = act[j % A];
    const float mu = o[j];
    const float raw = o[KA + j];
    const float ls = std::clamp(raw, t.ls_min, t.ls_max);
    const float inv_sigma = std::exp(-ls);
    const float zz = (a_i - mu) * inv_sigma;
    sums.nll += double(ls) + 0.5 * double(zz) * double(zz) + kHalfLog2Pi;
    // beta-NLL: sigma^(2 beta) as a constant weight (exactly 1 for the paper's beta = 0).
    const float w = t.beta > 0 ? std::exp(2.0f * t.beta * ls) * t.inv_bf : t.inv_bf;
    d[j] = -zz * inv_sigma * w;
    d[KA + j] = (raw > t.ls_min && raw < t.ls_max) ? (1.0f - zz * zz) * w : 0.0f;
  }
}

/// One sample's controlled-uncertainty terms: the constraint -lambda g on the largest deviation
/// of a head from the label, the multiplier's loss and the delta head's, with their gradients
/// (into d for the heads' means, dh for the lambda and delta heads hd).
void controlled_row(const LossTerms& t, int K, int A, const float* o, const float* act,
                    const float* hd, float* d, float* dh, LossSums& sums) {
  for (int i = 0; i < A; ++i) {
    int kmax = 0;
    float dev = -1.0f;
    for (int k = 0; k < K; ++k) {
      const float dk = std::abs(act[i] - o[k * A + i]);
      if (dk > dev) {
        dev = dk;
        kmax = k;
      }
    }
    const double g = std::log(double(dev) / t.sigma_bar + t.eps);
    const double lambda = hd[i];
    const double raw = hd[A + i];
    const double sig = 1.0 / (1.0 + std::exp(-raw));
    const double delta = t.Dm * sig;
    const double e = t.g_lo + delta - g;
    sums.constraint += -lambda * g;
    sums.lambda_loss += -lambda * e;
    const double coef = std::abs(e) > t.e_bar ? (e > 0 ? 1.0 : (e < 0 ? -1.0 : 0.0)) : lambda;
    sums.delta_loss += delta * coef;
    sums.g_sum += g;
    sums.violations += (g < t.g_lo || g > t.g_hi) ? 1 : 0;
    // -lambda g: only the argmax head's mean receives the gradient; lambda is constant.
    const float diff = act[i] - o[kmax * A + i];
    const float sgn = diff > 0 ? 1.0f : (diff < 0 ? -1.0f : 0.0f);
    d[kmax * A + i] +=
        static_cast<float>(lambda * sgn / (double(dev) + t.eps * t.sigma_bar) * t.inv_b);
    dh[i] = static_cast<float>(-e * t.inv_b);  // d(-lambda e)/d lambda
    dh[A + i] = static_cast<float>(coef * t.Dm * sig * (1.0 - sig) * t.inv_b);  // d(delta c)/d raw
  }
}

}  // namespace

void PolicyTrainer::Impl::forward(const EnsemblePolicy& p, const MatF& states, bool controlled) {
  const PolicyConfig& c = p.config();
  const int A = c.action_dim;
  const int H = static_cast<int>(c.hidden.size());
  const auto& L = p.layers();
  x = (states.rowwise() - p.input_mean().transpose()).array().rowwise() *
      p.input_inv_std().transpose().array();
  for (int l = 0; l < H; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const MatF& in = l == 0 ? x : a[li - 1];
    z[li].noalias() = in * L[li].weight.transpose();
    z[li].rowwise() += L[li].bias.transpose();
    activate(c.activation, z[li], a[li]);
  }
  const MatF& feat = a[static_cast<std::size_t>(H - 1)];
  const auto& Lo = L[static_cast<std::size_t>(H)];
  out.noalias() = feat * Lo.weight.transpose();
  out.rowwise() += Lo.bias.transpose();
  if (!controlled) return;
  const auto& Ll = L[static_cast<std::size_t>(H + 1)];
  const auto& Ld = L[static_cast<std::size_t>(H + 2)];
  head_w.resize(2 * A, feat.cols());
  head_w.topRows(A) = Ll.weight;
  head_w.bottomRows(A) = Ld.weight;
  heads.noalias() = feat * head_w.transpose();
  heads.leftCols(A).rowwise() += Ll.bias.transpose();
  heads.rightCols(A).rowwise() += Ld.bias.transpose();
}

double PolicyTrainer::Impl::losses(const EnsemblePolicy& p, const LossConfig& loss,
                                   const MatF& actions) {
  const PolicyConfig& c = p.config();
  const int B = static_cast<int>(actions.rows());
  const int A = c.action_dim, K = c.heads, KA = K * A;
  const bool ctrl = loss.controlled;
  const LossTerms t(c, loss, B);
  LossSums sums;
  for (int s = 0; s < B; ++s) {
    const float* o = out.data() + static_cast<Eigen::Index>(s) * 2 * KA;
    float* d = d_out.data() + static_cast<Eigen::Index>(s) * 2 * KA;
    const float* act = actions.data() + static_cast<Eigen::Index>(s) * A;
    nll_row(t, KA, A, o, act, d, sums);
    if (!ctrl) continue;
    const float* hd = heads.data() + static_cast<Eigen::Index>(s) * 2 * A;
    float* dh = d_heads.data() + static_cast<Eigen::Index>(s) * 2 * A;
    controlled_row(t, K, A, o, act, hd, d, dh, sums);
  }
  TrainStats& st = stats;
  st.nll = sums.nll * t.inv_b;
  st.constraint = sums.constraint * t.inv_b;
  st.lambda_loss = sums.lambda_loss * t.inv_b;
  st.delta_loss = sums.delta_loss * t.inv_b;
  st.g_mean = ctrl ? sums.g_sum / (double(B) * A) : 0.0;
  st.violation = ctrl ? double(sums.violations) / (double(B) * A) : 0.0;
  st.samples = B;
  return st.nll + st.constraint + st.lambda_loss + st.delta_loss;
}

void PolicyTrainer::Impl::backward(const EnsemblePolicy& p, bool controlled) {
  // Gradients are written straight into the flat buffer.
  const PolicyConfig& c = p.config();
  const int A = c.action_dim;
  const int H = static_cast<int>(c.hidden.size());
  const auto& L = p.layers();
  const MatF& feat = a[static_cast<std::size_t>(H - 1)];
  float* g = grad.data();
  auto wmap = [&](std::size_t layer) {
    const auto& W = L[layer].weight;
    return Eigen::Map<MatF>(g + offset[layer], W.rows(), W.cols());
  };
  auto bmap = [&](std::size_t layer) {
    const auto& W = L[layer].weight;
    return Eigen::Map<VecF>(g + offset[layer] + W.size(), L[layer].bias.size());
  };
  const auto ho = static_cast<std::size_t>(H);
  wmap(ho).noalias() = d_out.transpose() * feat;
  bmap(ho) = d_out.colwise().sum().transpose();
  if (controlled) {
    wmap(ho + 1).noalias() = d_heads.leftCols(A).transpose() * feat;
    bmap(ho + 1) = d_heads.leftCols(A).colwise().sum().transpose();
    wmap(ho + 2).noalias() = d_heads.rightCols(A).transpose() * feat;
    bmap(ho + 2) = d_heads.rightCols(A).colwise().sum().transpose();
  } else {
    wmap(ho + 1).setZero();
    bmap(ho + 1).setZero();
    wmap(ho + 2).setZero();
    bmap(ho + 2).setZero();
  }
  // Trunk: the lambda and delta heads stop their gradient here, only the K heads flow back.
  d_a[ho - 1].noalias() = d_out * L[ho].weight;
  for (int l = H - 1; l >= 0; --l) {
    const auto li = static_cast<std::size_t>(l);
    MatF& dz = d_a[li];
    backprop_activation(c.activation, z[li], a[li], dz);
    const MatF& in = l == 0 ? x : a[li - 1];
    wmap(li).noalias() = dz.transpose() * in;
    bmap(li) = dz.colwise().sum().transpose();
    if (l > 0) d_a[li - 1].noalias() = dz * L[li].weight;  // no gradient wrt the input
  }
}

double PolicyTrainer::loss_and_gradient(const MatF& states, const MatF& actions, VecF* gradient) {
  check_batch(policy_.config(), states, actions);
  Impl& m = *impl_;
  m.resize(policy_, static_cast<int>(states.rows()));
  m.forward(policy_, states, loss_.controlled);
  const double total = m.losses(policy_, loss_, actions);
  m.backward(policy_, loss_.controlled);
  if (gradient != nullptr) *gradient = m.grad;
  return total;
}

TrainStats PolicyTrainer::update(const MatF& states, const MatF& actions) {
  const double loss = loss_and_gradient(states, actions, nullptr);
  // A non-finite loss (NaN or huge states or actions, divergence) skips the step: the parameters
  // stay as they were and the caller sees the non-finite value in the returned statistics.
  if (!std::isfinite(loss)) return impl_->stats;
  // Refresh the value pointers: the policy may have been assigned a copy since the last update.
  auto& layers = policy_.layers();
  if (impl_->views.size() != 2 * layers.size())
    throw std::logic_error("the policy's layer structure changed under its trainer");
  for (std::size_t i = 0; i < layers.size(); ++i) {
    impl_->views[2 * i].value = layers[i].weight.data();
    impl_->views[2 * i + 1].value = layers[i].bias.data();
  }
  optimizer_->step(impl_->views);
  return impl_->stats;
}

}  // namespace cubedagger
