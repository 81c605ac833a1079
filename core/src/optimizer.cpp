#include "cubedagger/optimizer.hpp"

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cubedagger {

OptimizerConfig OptimizerConfig::adaterm(double lr) {
  OptimizerConfig c;
  c.kind = OptimizerKind::kAdaTerm;
  c.lr = lr;
  c.beta1 = 0.9;
  c.beta2 = 0.9;
  c.eps = 1e-5;
  c.k_dof = 1.0;
  c.beta_dof = 0.9;
  return c;
}

OptimizerConfig OptimizerConfig::adam(double lr) {
  OptimizerConfig c;
  c.kind = OptimizerKind::kAdam;
  c.lr = lr;
  c.beta1 = 0.9;
  c.beta2 = 0.999;
  c.eps = 1e-8;
  c.k_dof = std::numeric_limits<double>::infinity();
  c.beta_dof = 0.9;
  return c;
}

namespace {

using ArrF = Eigen::ArrayXf;
using MapA = Eigen::Map<Eigen::ArrayXf>;
using CMapA = Eigen::Map<const Eigen::ArrayXf>;

void check_config(const OptimizerConfig& c) {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("invalid optimizer configuration: " + what);
  };
  if (!(c.lr >= 0) || !std::isfinite(c.lr)) fail("lr must be finite and >= 0");
  if (!(c.beta1 >= 0 && c.beta1 < 1)) fail("beta1 must lie in [0, 1)");
  if (!(c.beta2 >= 0 && c.beta2 < 1)) fail("beta2 must lie in [0, 1)");
  if (!(c.eps > 0) || !std::isfinite(c.eps)) fail("eps must be finite and > 0");
  if (c.kind == OptimizerKind::kAdaTerm) {
    if (!(c.k_dof > 0)) fail("k_dof must be > 0 (infinity gives the Adam-like limit)");
    if (!(c.beta_dof >= 0 && c.beta_dof < 1)) fail("beta_dof must lie in [0, 1)");
  }
}

/// Moments of one tensor.
struct TensorState {
  ArrF m, v;
  double nu = 0;  // AdaTerm degrees of freedom (unused by Adam)
  // Accumulated bias corrections of BiasCorrection::kAdaptive (unused otherwise).
  double c1 = 0, c2 = 0;
};

/// Common bookkeeping: the state layout and its (de)serialisation.
/// state() = [kind + 1, t, N, then per tensor: size, nu, m[size], v[size]]; with the adaptive
/// bias correction the first entry is kind + 1 + kAdaptiveTag and each tensor's nu is followed
/// by its two accumulated corrections.
constexpr double kAdaptiveTag = 16;

class OptimizerBase : public Optimizer {
 public:
  explicit OptimizerBase(const OptimizerConfig& c) : config_(c) { check_config(c); }
  std::int64_t steps() const override { return t_; }
  const OptimizerConfig& config() const override { return config_; }

  std::vector<double> state() const override {
    std::vector<double> s;
    const bool adaptive = adaptive_correction();
    std::size_t n = 3;
    for (const auto& ts : tensors_)
      n += 2 + (adaptive ? 2 : 0) + 2 * static_cast<std::size_t>(ts.m.size());
    s.reserve(n);
    s.push_back(kind_tag());
    s.push_back(static_cast<double>(t_));
    s.push_back(static_cast<double>(tensors_.size()));
    for (const auto& ts : tensors_) {
      s.push_back(static_cast<double>(ts.m.size()));
      s.push_back(ts.nu);
      if (adaptive) {
        s.push_back(ts.c1);
        s.push_back(ts.c2);
      }
      s.insert(s.end(), ts.m.data(), ts.m.data() + ts.m.size());
      s.insert(s.end(), ts.v.data(), ts.v.data() + ts.v.size());
    }
    return s;
  }

  void set_state(const std::vector<double>& s) override {
    if (s.empty()) {  // a fresh optimiser
      tensors_.clear();
      t_ = 0;
      return;
    }
    auto fail = [](const std::string& what) {
      throw std::runtime_error("cannot restore the optimiser state: " + what +
                               "; train from a fresh optimiser (drop the saved state) instead");
    };
    if (s.size() < 3) fail("the state is too short (" + std::to_string(s.size()) + " values)");
    const bool adaptive = adaptive_correction();
    if (s[0] != kind_tag())
      fail(std::string("it belongs to another optimiser than ") + to_string(config_.kind) +
           " with the " + to_string(config_.bias_correction) + " bias correction");
    const std::size_t extra = adaptive ? 2 : 0;
    if (!(s[1] >= 0) || s[1] != std::floor(s[1])) fail("the step counter is invalid");
    if (!(s[2] >= 0) || s[2] != std::floor(s[2]) || s[2] > double(s.size()))
      fail("the tensor count is invalid");
    std::vector<TensorState> ts(static_cast<std::size_t>(s[2]));
    std::size_t o = 3;
    for (auto& t : ts) {
      if (o + 2 + extra > s.size()) fail("the state is truncated");
      const double sz = s[o];
      if (!(sz >= 0) || sz != std::floor(sz) ||
          o + 2 + extra + 2 * static_cast<std::size_t>(sz) > s.size())
        fail("the state is truncated or a tensor size is invalid");
      const auto n = static_cast<Eigen::Index>(sz);
      t.nu = s[o + 1];
      if (adaptive) {
        t.c1 = s[o + 2];
        t.c2 = s[o + 3];
      }
      const std::size_t base = o + 2 + extra;
      t.m.resize(n);
      t.v.resize(n);
      for (Eigen::Index j = 0; j < n; ++j) {
        t.m(j) = static_cast<float>(s[base + static_cast<std::size_t>(j)]);
        t.v(j) = static_cast<float>(s[base + static_cast<std::size_t>(n + j)]);
      }
      o = base + 2 * static_cast<std::size_t>(n);
    }
    if (o != s.size()) fail("the state has " + std::to_string(s.size() - o) + " values too many");
    tensors_ = std::move(ts);
    t_ = static_cast<std::int64_t>(s[1]);
  }

  void step(const std::vector<ParamView>& params) override {
    if (tensors_.empty() && t_ == 0) {
      tensors_.resize(params.size());
      for (std::size_t i = 0; i < params.size(); ++i) init_tensor(tensors_[i], params[i].size);
    }
    if (tensors_.size() != params.size())
      throw std::runtime_error("optimiser step on " + std::to_string(params.size()) +
                               " tensors, but its state holds " + std::to_string(tensors_.size()) +
                               "; the parameter list must not change between steps");
    for (std::size_t i = 0; i < params.size(); ++i)
      if (tensors_[i].m.size() != params[i].size)
        throw std::runtime_error("optimiser tensor " + std::to_string(i) + " has " +
                                 std::to_string(params[i].size) + " values, but its state " +
                                 std::to_string(tensors_[i].m.size()) +
                                 "; the parameter list must not change between steps");
    ++t_;
    const double bc1 = 1.0 - std::pow(config_.beta1, double(t_));
    const double bc2 = 1.0 - std::pow(config_.beta2, double(t_));
    for (std::size_t i = 0; i < params.size(); ++i) update_tensor(tensors_[i], params[i], bc1, bc2);
  }

 protected:
  bool adaptive_correction() const {
    return config_.kind == OptimizerKind::kAdaTerm &&
           config_.bias_correction == BiasCorrection::kAdaptive;
  }
  double kind_tag() const {
    return static_cast<double>(config_.kind) + 1.0 + (adaptive_correction() ? kAdaptiveTag : 0);
  }
  virtual void init_tensor(TensorState& ts, Eigen::Index n) const = 0;
  virtual void update_tensor(TensorState& ts, const ParamView& p, double bc1, double bc2) = 0;

  OptimizerConfig config_;
  std::vector<TensorState> tensors_;
  std::int64_t t_ = 0;
};

/// AdaTerm (Ilboudo, Kobayashi, Sugimoto 2023): Student-t robust moments with an adaptive degree
/// of freedom per tensor. Elementwise arithmetic in float, per-tensor scalars in double.
class AdaTerm final : public OptimizerBase {
 public:
  using OptimizerBase::OptimizerBase;

 protected:
  void init_tensor(TensorState& ts, Eigen::Index n) const override {
    ts.m.setZero(n);
    ts.v.setConstant(n, static_cast<float>(config_.eps * config_.eps));
    ts.nu = config_.k_dof + config_.eps;
  }

  void update_tensor(TensorState& ts, const ParamView& p, double bc1, double bc2) override {
    const Eigen::Index n = p.size;
    if (n == 0) return;
    const double eps = config_.eps, eps2 = eps * eps;
    const float eps2f = static_cast<float>(eps2);
    const double lr = config_.lr;
    double tau1, tau2, inv_nu_d = 0;
    float d_scalar = 0;
    const bool adam_like = std::isinf(config_.k_dof);
    if (adam_like) {
      tau1 = 1.0 - config_.beta1;
      tau2 = 1.0 - config_.beta2;
    } else {
      // D = mean over the tensor of (g - m)^2 / v, with the old m.
      double dsum = 0;
      const float* gp = p.grad;
      const float* mp = ts.m.data();
      const float* vp = ts.v.data();
      // Blocked float partial sums accumulated in double: vectorised and accurate.
      constexpr Eigen::Index kBlock = 1024;
      for (Eigen::Index o = 0; o < n; o += kBlock) {
        const Eigen::Index len = std::min(kBlock, n - o);
        CMapA gb(gp + o, len), mb(mp + o, len), vb(vp + o, len);
        dsum += static_cast<double>(((gb - mb).square() / vb).sum());
      }
      const double D = dsum / double(n);
      const double nu = ts.nu;
      const double w = (nu + 1.0) / (nu + D);
      const double tau = w * nu / (nu + 1.0);
      tau1 = tau * (1.0 - config_.beta1);
      tau2 = tau * (1.0 - config_.beta2);
      const double w_nu = w - std::log(w);
      const double r = (nu + 1.0) / nu;
      const double W = std::max(r - std::log(r), -std::log(double(FLT_MIN)));
      const double tau_nu = (w_nu / W) * (1.0 - config_.beta_dof);
      const double nu_target =
          ((nu + 2.0) / (nu + 1.0) + nu) / w_nu * (1.0 - config_.k_dof / nu) + config_.k_dof + eps;
      ts.nu = (1.0 - tau_nu) * nu + tau_nu * nu_target;
      d_scalar = static_cast<float>(D);
      inv_nu_d = 1.0 / nu;
    }
    if (adaptive_correction()) {
      // The reference code's adabias_corr: corrections that accumulate the taus taken.
      ts.c1 = ts.c1 * (1.0 - tau1) + tau1;
      ts.c2 = ts.c2 * (1.0 - tau2) + tau2;
      // A tau that underflowed to 0 took nothing in: m stays 0 and the step is 0, not 0 / 0.
      bc1 = std::max(ts.c1, 1e-30);
      bc2 = std::max(ts.c2, 1e-30);
    }
    const float t1 = static_cast<float>(tau1), t2 = static_cast<float>(tau2);
    const float step_size = static_cast<float>(lr / bc1);
    const float inv_bc2 = static_cast<float>(1.0 / bc2);
    const float inv_nu = static_cast<float>(inv_nu_d);
    float* mp = ts.m.data();
    float* vp = ts.v.data();
    constexpr Eigen::Index kBlock = 1024;
    alignas(64) float dbuf[kBlock];
    for (Eigen::Index o = 0; o < n; o += kBlock) {
      const Eigen::Index len = std::min(kBlock, n - o);
      CMapA gb(p.grad + o, len);
      MapA mb(mp + o, len), vb(vp + o, len), tb(p.value + o, len), d(dbuf, len);
      d = (gb - mb).square();  // with the old m
      if (adam_like)
        d += eps2f;
      else
        d += ((d - d_scalar * vb) * inv_nu).max(eps2f);
      mb += t1 * (gb - mb);
      vb += t2 * (d - vb);
      tb -= step_size * mb / (vb * inv_bc2).sqrt();
    }
  }
};

/// Adam (Kingma and Ba 2015) with bias correction; eps added to the corrected root.
class Adam final : public OptimizerBase {
 public:
  using OptimizerBase::OptimizerBase;

 protected:
  void init_tensor(TensorState& ts, Eigen::Index n) const override {
    ts.m.setZero(n);
    ts.v.setZero(n);
    ts.nu = 0;
  }

  void update_tensor(TensorState& ts, const ParamView& p, double bc1, double bc2) override {
    const Eigen::Index n = p.size;
    if (n == 0) return;
    CMapA g(p.grad, n);
    MapA theta(p.value, n), m(ts.m.data(), n), v(ts.v.data(), n);
    const float b1 = static_cast<float>(config_.beta1), b2 = static_cast<float>(config_.beta2);
    const float step_size = static_cast<float>(config_.lr / bc1);
    const float inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(bc2));
    const float eps = static_cast<float>(config_.eps);
    m = b1 * m + (1.0f - b1) * g;
    v = b2 * v + (1.0f - b2) * g.square();
    theta -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
  }
};

}  // namespace

std::unique_ptr<Optimizer> make_optimizer(const OptimizerConfig& config) {
  switch (config.kind) {
    case OptimizerKind::kAdaTerm:
      return std::make_unique<AdaTerm>(config);
    case OptimizerKind::kAdam:
      return std::make_unique<Adam>(config);
  }
  throw std::invalid_argument("unknown optimizer kind " +
                              std::to_string(static_cast<int>(config.kind)));
}

}  // namespace cubedagger
