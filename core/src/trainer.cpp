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

double PolicyTrainer::loss_and_gradient(const MatF& states, const MatF& actions, VecF* gradient) {
  const PolicyConfig& c = policy_.config();
  const int B = static_cast<int>(states.rows());
  const int S = c.state_dim, A = c.action_dim, K = c.heads, KA = K * A;
  const int H = static_cast<int>(c.hidden.size());
  if (B == 0) throw std::invalid_argument("training batch is empty");
  if (states.cols() != S || actions.cols() != A || actions.rows() != B)
    throw std::invalid_argument("training batch is " + std::to_string(states.rows()) + " x " +
                                std::to_string(states.cols()) + " states and " +
                                std::to_string(actions.rows()) + " x " +
                                std::to_string(actions.cols()) + " actions; the policy needs B x " +
                                std::to_string(S) + " and B x " + std::to_string(A));
  Impl& m = *impl_;
  m.resize(policy_, B);
  auto& L = policy_.layers();
  const bool ctrl = loss_.controlled;

  // Forward.
  m.x = (states.rowwise() - policy_.input_mean().transpose()).array().rowwise() *
        policy_.input_inv_std().transpose().array();
  for (int l = 0; l < H; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const MatF& in = l == 0 ? m.x : m.a[li - 1];
    m.z[li].noalias() = in * L[li].weight.transpose();
    m.z[li].rowwise() += L[li].bias.transpose();
    activate(c.activation, m.z[li], m.a[li]);
  }
  const MatF& feat = m.a[static_cast<std::size_t>(H - 1)];
  const auto& Lo = L[static_cast<std::size_t>(H)];
  m.out.noalias() = feat * Lo.weight.transpose();
  m.out.rowwise() += Lo.bias.transpose();
  if (ctrl) {
    const auto& Ll = L[static_cast<std::size_t>(H + 1)];
    const auto& Ld = L[static_cast<std::size_t>(H + 2)];
    m.head_w.resize(2 * A, feat.cols());
    m.head_w.topRows(A) = Ll.weight;
    m.head_w.bottomRows(A) = Ld.weight;
    m.heads.noalias() = feat * m.head_w.transpose();
    m.heads.leftCols(A).rowwise() += Ll.bias.transpose();
    m.heads.rightCols(A).rowwise() += Ld.bias.transpose();
  }

  // Losses and their gradients with respect to the head outputs (mean over the batch).
  const double inv_b = 1.0 / B;
  const float inv_bf = static_cast<float>(inv_b);
  const float ls_min = c.log_scale_min, ls_max = c.log_scale_max;
  const double sigma_bar = loss_.sigma_bar, eps = loss_.eps;
  const float beta = static_cast<float>(loss_.nll_beta);
  const double Dm = loss_.domain(), e_bar = loss_.e_bar_fraction * Dm;
  const double g_lo = std::log(2.0 * eps), g_hi = std::log1p(eps);
  double nll = 0, constraint = 0, lambda_loss = 0, delta_loss = 0, g_sum = 0;
  std::int64_t violations = 0;
  for (int s = 0; s < B; ++s) {
    const float* o = m.out.data() + static_cast<Eigen::Index>(s) * 2 * KA;
    float* d = m.d_out.data() + static_cast<Eigen::Index>(s) * 2 * KA;
    const float* act = actions.data() + static_cast<Eigen::Index>(s) * A;
    for (int j = 0; j < KA; ++j) {
      const float a_i = act[j % A];
      const float mu = o[j];
      const float raw = o[KA + j];
      const float ls = std::clamp(raw, ls_min, ls_max);
      const float inv_sigma = std::exp(-ls);
      const float zz = (a_i - mu) * inv_sigma;
      nll += double(ls) + 0.5 * double(zz) * double(zz) + kHalfLog2Pi;
      // beta-NLL: sigma^(2 beta) as a constant weight (exactly 1 for the paper's beta = 0).
      const float w = beta > 0 ? std::exp(2.0f * beta * ls) * inv_bf : inv_bf;
      d[j] = -zz * inv_sigma * w;
      d[KA + j] = (raw > ls_min && raw < ls_max) ? (1.0f - zz * zz) * w : 0.0f;
    }
    if (!ctrl) continue;
    const float* hd = m.heads.data() + static_cast<Eigen::Index>(s) * 2 * A;
    float* dh = m.d_heads.data() + static_cast<Eigen::Index>(s) * 2 * A;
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
      const double g = std::log(double(dev) / sigma_bar + eps);
      const double lambda = hd[i];
      const double raw = hd[A + i];
      const double sig = 1.0 / (1.0 + std::exp(-raw));
      const double delta = Dm * sig;
      const double e = g_lo + delta - g;
      constraint += -lambda * g;
      lambda_loss += -lambda * e;
      const double coef = std::abs(e) > e_bar ? (e > 0 ? 1.0 : (e < 0 ? -1.0 : 0.0)) : lambda;
      delta_loss += delta * coef;
      g_sum += g;
      violations += (g < g_lo || g > g_hi) ? 1 : 0;
      // -lambda g: only the argmax head's mean receives the gradient; lambda is constant.
      const float diff = act[i] - o[kmax * A + i];
      const float sgn = diff > 0 ? 1.0f : (diff < 0 ? -1.0f : 0.0f);
      d[kmax * A + i] += static_cast<float>(lambda * sgn / (double(dev) + eps * sigma_bar) * inv_b);
      dh[i] = static_cast<float>(-e * inv_b);  // d(-lambda e)/d lambda
      dh[A + i] = static_cast<float>(coef * Dm * sig * (1.0 - sig) * inv_b);  // d(delta c)/d raw
    }
  }
  TrainStats& st = m.stats;
  st.nll = nll * inv_b;
  st.constraint = constraint * inv_b;
  st.lambda_loss = lambda_loss * inv_b;
  st.delta_loss = delta_loss * inv_b;
  st.g_mean = ctrl ? g_sum / (double(B) * A) : 0.0;
  st.violation = ctrl ? double(violations) / (double(B) * A) : 0.0;
  st.samples = B;
  const double total = st.nll + st.constraint + st.lambda_loss + st.delta_loss;

  {
    // Backward. Gradients are written straight into the flat buffer.
    float* g = m.grad.data();
    auto wmap = [&](std::size_t layer) {
      const auto& W = L[layer].weight;
      return Eigen::Map<MatF>(g + m.offset[layer], W.rows(), W.cols());
    };
    auto bmap = [&](std::size_t layer) {
      const auto& W = L[layer].weight;
      return Eigen::Map<VecF>(g + m.offset[layer] + W.size(), L[layer].bias.size());
    };
    const auto ho = static_cast<std::size_t>(H);
    wmap(ho).noalias() = m.d_out.transpose() * feat;
    bmap(ho) = m.d_out.colwise().sum().transpose();
    if (ctrl) {
      wmap(ho + 1).noalias() = m.d_heads.leftCols(A).transpose() * feat;
      bmap(ho + 1) = m.d_heads.leftCols(A).colwise().sum().transpose();
      wmap(ho + 2).noalias() = m.d_heads.rightCols(A).transpose() * feat;
      bmap(ho + 2) = m.d_heads.rightCols(A).colwise().sum().transpose();
    } else {
      wmap(ho + 1).setZero();
      bmap(ho + 1).setZero();
      wmap(ho + 2).setZero();
      bmap(ho + 2).setZero();
    }
    // Trunk: the lambda and delta heads stop their gradient here, only the K heads flow back.
    m.d_a[ho - 1].noalias() = m.d_out * Lo.weight;
    for (int l = H - 1; l >= 0; --l) {
      const auto li = static_cast<std::size_t>(l);
      MatF& dz = m.d_a[li];
      backprop_activation(c.activation, m.z[li], m.a[li], dz);
      const MatF& in = l == 0 ? m.x : m.a[li - 1];
      wmap(li).noalias() = dz.transpose() * in;
      bmap(li) = dz.colwise().sum().transpose();
      if (l > 0) m.d_a[li - 1].noalias() = dz * L[li].weight;  // no gradient wrt the input
    }
    if (gradient != nullptr) *gradient = m.grad;
  }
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
