#include "cubedagger/policy.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "cubedagger/random.hpp"

namespace cubedagger {

namespace {

// Sub-stream ids of Rng::derive for the initialisation of each part of the network.
constexpr std::uint64_t kHiddenStream = 0x100;
constexpr std::uint64_t kHeadStream = 0x200;
constexpr std::uint64_t kLambdaStream = 0x300;
constexpr std::uint64_t kDeltaStream = 0x301;

// Gain of the fan-in initialisation per activation (He for the rectifiers, LeCun-like for tanh).
double init_gain(Activation a) {
  switch (a) {
    case Activation::kRelu:
    case Activation::kElu:
    case Activation::kSilu:
      return std::sqrt(2.0);
    case Activation::kTanh:
      return 5.0 / 3.0;
  }
  return 1.0;
}

template <class Block>
void apply_activation(Activation act, Block&& x) {
  switch (act) {
    case Activation::kRelu:
      x = x.array().max(0.0f);
      break;
    case Activation::kTanh:
      x = x.array().tanh();
      break;
    case Activation::kElu:
      x = (x.array() > 0.0f).select(x.array(), x.array().exp() - 1.0f);
      break;
    case Activation::kSilu:
      x = x.array() / (1.0f + (-x.array()).exp());
      break;
  }
}

}  // namespace

PolicyConfig PolicyConfig::simulation(int state_dim, int action_dim) {
  PolicyConfig c;
  c.state_dim = state_dim;
  c.action_dim = action_dim;
  c.heads = 10;
  c.hidden = {100, 100};
  return c;
}

PolicyConfig PolicyConfig::real_robot(int state_dim, int action_dim) {
  PolicyConfig c;
  c.state_dim = state_dim;
  c.action_dim = action_dim;
  c.heads = 10;
  c.hidden = {512, 256};
  return c;
}

void PolicyConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("invalid policy configuration: " + what);
  };
  if (state_dim <= 0) fail("state_dim is " + std::to_string(state_dim) + "; it must be at least 1");
  if (action_dim <= 0)
    fail("action_dim is " + std::to_string(action_dim) + "; it must be at least 1");
  if (heads <= 0) fail("heads (K) is " + std::to_string(heads) + "; it must be at least 1");
  if (hidden.empty()) fail("no hidden layer; give at least one hidden layer size");
  for (std::size_t i = 0; i < hidden.size(); ++i)
    if (hidden[i] <= 0)
      fail("hidden layer " + std::to_string(i) + " has " + std::to_string(hidden[i]) +
           " units; every hidden layer needs at least 1");
  if (!(log_scale_min < log_scale_max) || !std::isfinite(log_scale_min) ||
      !std::isfinite(log_scale_max))
    fail("log_scale_min (" + std::to_string(log_scale_min) + ") must be finite and below " +
         "log_scale_max (" + std::to_string(log_scale_max) + ")");
}

void PolicyOutput::resize(int heads, int action_dim) {
  mean.resize(heads, action_dim);
  log_scale.resize(heads, action_dim);
  lambda.resize(action_dim);
  delta.resize(action_dim);
}

EnsemblePolicy::EnsemblePolicy(const PolicyConfig& config, std::uint64_t seed) : config_(config) {
  config_.validate();
  const int S = config_.state_dim, A = config_.action_dim, K = config_.heads;
  const int H = static_cast<int>(config_.hidden.size());
  const double gain = init_gain(config_.activation);

  // Hidden layers: normal with std gain / sqrt(fan_in), zero bias.
  int fan_in = S;
  for (int l = 0; l < H; ++l) {
    const int n = config_.hidden[static_cast<std::size_t>(l)];
    Layer layer;
    layer.weight.resize(n, fan_in);
    layer.bias.setZero(n);
    Rng rng(Rng::derive(seed, kHiddenStream + static_cast<std::uint64_t>(l)));
    const double std = gain / std::sqrt(double(fan_in));
    for (Eigen::Index i = 0; i < layer.weight.size(); ++i)
      layer.weight.data()[i] = static_cast<float>(std * rng.normal());
    layers_.push_back(std::move(layer));
    fan_in = n;
  }

  // K-head output layer. Every head draws its rows (mean and log scale) and biases from its own
  // stream, so the heads start different and the ensemble is diverse at every state. Uniform in
  // +-1/sqrt(fan_in) (the usual linear-layer default); log-scale biases start at 0 (sigma = 1).
  {
    Layer out;
    out.weight.resize(2 * K * A, fan_in);
    out.bias.setZero(2 * K * A);
    const double bound = 1.0 / std::sqrt(double(fan_in));
    for (int k = 0; k < K; ++k) {
      Rng rng(Rng::derive(seed, kHeadStream + static_cast<std::uint64_t>(k)));
      for (int part = 0; part < 2; ++part) {
        for (int i = 0; i < A; ++i) {
          const int row = part * K * A + k * A + i;
          for (int j = 0; j < fan_in; ++j)
            out.weight(row, j) = static_cast<float>(rng.uniform(-bound, bound));
          if (part == 0) out.bias(row) = static_cast<float>(rng.uniform(-bound, bound));
        }
      }
    }
    layers_.push_back(std::move(out));
  }

  // Lambda and delta heads: small weights so that lambda starts near 0 and delta near D / 2.
  for (std::uint64_t stream : {kLambdaStream, kDeltaStream}) {
    Layer head;
    head.weight.resize(A, fan_in);
    head.bias.setZero(A);
    Rng rng(Rng::derive(seed, stream));
    const double bound = 0.1 / std::sqrt(double(fan_in));
    for (Eigen::Index i = 0; i < head.weight.size(); ++i)
      head.weight.data()[i] = static_cast<float>(rng.uniform(-bound, bound));
    layers_.push_back(std::move(head));
  }

  in_mean_.setZero(S);
  in_inv_std_.setOnes(S);
}

void EnsemblePolicy::set_input_normalization(const VecF& mean, const VecF& inv_std) {
  if (mean.size() != config_.state_dim || inv_std.size() != config_.state_dim)
    throw std::invalid_argument("input normalisation has " + std::to_string(mean.size()) +
                                " means and " + std::to_string(inv_std.size()) +
                                " inverse stds; the policy's state has " +
                                std::to_string(config_.state_dim) + " dimensions");
  if (!mean.allFinite() || !inv_std.allFinite())
    throw std::invalid_argument(
        "input normalisation contains non-finite values; check the dataset's states");
  in_mean_ = mean;
  in_inv_std_ = inv_std;
}

std::size_t EnsemblePolicy::parameter_count() const {
  std::size_t n = 0;
  for (const auto& l : layers_) n += static_cast<std::size_t>(l.weight.size() + l.bias.size());
  return n;
}

VecF EnsemblePolicy::parameters() const {
  VecF flat(static_cast<Eigen::Index>(parameter_count()));
  Eigen::Index o = 0;
  for (const auto& l : layers_) {
    std::copy_n(l.weight.data(), l.weight.size(), flat.data() + o);
    o += l.weight.size();
    std::copy_n(l.bias.data(), l.bias.size(), flat.data() + o);
    o += l.bias.size();
  }
  return flat;
}

void EnsemblePolicy::set_parameters(const VecF& flat) {
  if (static_cast<std::size_t>(flat.size()) != parameter_count())
    throw std::invalid_argument("parameter vector has " + std::to_string(flat.size()) +
                                " entries; this policy has " + std::to_string(parameter_count()));
  Eigen::Index o = 0;
  for (auto& l : layers_) {
    std::copy_n(flat.data() + o, l.weight.size(), l.weight.data());
    o += l.weight.size();
    std::copy_n(flat.data() + o, l.bias.size(), l.bias.data());
    o += l.bias.size();
  }
}

bool EnsemblePolicy::same_parameters(const EnsemblePolicy& other) const {
  const PolicyConfig &a = config_, &b = other.config_;
  if (a.state_dim != b.state_dim || a.action_dim != b.action_dim || a.heads != b.heads ||
      a.hidden != b.hidden || a.activation != b.activation || a.log_scale_min != b.log_scale_min ||
      a.log_scale_max != b.log_scale_max)
    return false;
  if (slack_domain_ != other.slack_domain_) return false;
  if (layers_.size() != other.layers_.size()) return false;
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() &&
           std::equal(x.data(), x.data() + x.size(), y.data(),
                      [](float u, float v) { return std::memcmp(&u, &v, sizeof(float)) == 0; });
  };
  for (std::size_t i = 0; i < layers_.size(); ++i)
    if (!same(layers_[i].weight, other.layers_[i].weight) ||
        !same(layers_[i].bias, other.layers_[i].bias))
      return false;
  return same(in_mean_, other.in_mean_) && same(in_inv_std_, other.in_inv_std_);
}

void EnsemblePolicy::act(const float* state, PolicyOutput& out) const {
  const int S = config_.state_dim, A = config_.action_dim, K = config_.heads;
  const int H = static_cast<int>(config_.hidden.size());
  if (layers_.empty())
    throw std::logic_error(
        "EnsemblePolicy::act on a default-constructed policy; construct it "
        "from a PolicyConfig first");
  // Scratch: [0] normalised input, [1..H] hidden features, [H+1] head outputs, [H+2] lambda/delta
  // raw outputs. Sized on the first call only.
  if (scratch_.size() != static_cast<std::size_t>(H + 3)) {
    scratch_.resize(static_cast<std::size_t>(H + 3));
    scratch_[0].resize(S);
    for (int l = 0; l < H; ++l)
      scratch_[static_cast<std::size_t>(l + 1)].resize(config_.hidden[static_cast<std::size_t>(l)]);
    scratch_[static_cast<std::size_t>(H + 1)].resize(2 * K * A);
    scratch_[static_cast<std::size_t>(H + 2)].resize(2 * A);
  }
  if (out.mean.rows() != K || out.mean.cols() != A || out.log_scale.rows() != K ||
      out.log_scale.cols() != A || out.lambda.size() != A || out.delta.size() != A)
    out.resize(K, A);

  VecF& x = scratch_[0];
  x = (Eigen::Map<const VecF>(state, S) - in_mean_).cwiseProduct(in_inv_std_);
  for (int l = 0; l < H; ++l) {
    const Layer& L = layers_[static_cast<std::size_t>(l)];
    VecF& h = scratch_[static_cast<std::size_t>(l + 1)];
    h.noalias() = L.weight * scratch_[static_cast<std::size_t>(l)];
    h += L.bias;
    apply_activation(config_.activation, h);
  }
  const VecF& feat = scratch_[static_cast<std::size_t>(H)];
  VecF& o = scratch_[static_cast<std::size_t>(H + 1)];
  const Layer& Lo = layers_[static_cast<std::size_t>(H)];
  o.noalias() = Lo.weight * feat;
  o += Lo.bias;
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < A; ++i) {
      out.mean(k, i) = o(k * A + i);
      out.log_scale(k, i) =
          std::clamp(o(K * A + k * A + i), config_.log_scale_min, config_.log_scale_max);
    }
  VecF& r = scratch_[static_cast<std::size_t>(H + 2)];
  const Layer& Ll = layers_[static_cast<std::size_t>(H + 1)];
  const Layer& Ld = layers_[static_cast<std::size_t>(H + 2)];
  r.head(A).noalias() = Ll.weight * feat;
  r.tail(A).noalias() = Ld.weight * feat;
  out.lambda = r.head(A) + Ll.bias;
  for (int i = 0; i < A; ++i) {
    const float raw = r(A + i) + Ld.bias(i);
    out.delta(i) = slack_domain_ / (1.0f + std::exp(-raw));
  }
}

}  // namespace cubedagger
