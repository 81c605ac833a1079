#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "cubedagger/random.hpp"
#include "cubedagger/vision/echo_state.hpp"

namespace cubedagger::vision {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("echo-state network: " + what);
}

// Spectral radius from the growth rate of ||W^k x||: the slope of log ||W^k x|| over the last
// two thirds of `iterations` steps (least squares), which cancels the constant of the transient
// and averages the oscillation of complex dominant pairs. A dense eigen-decomposition of a
// 512 x 512 matrix takes seconds; this takes milliseconds and agrees to about 1e-3.
double estimate_spectral_radius(const Eigen::SparseMatrix<double, Eigen::RowMajor>& w, Rng& rng,
                                int iterations = 4000) {
  Eigen::VectorXd x(w.rows()), y(w.rows());
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = rng.normal();
  x.normalize();
  double log_norm = 0;
  const int first = iterations / 3;
  double sk = 0, sl = 0, skk = 0, skl = 0;
  int n = 0;
  for (int k = 1; k <= iterations; ++k) {
    y.noalias() = w * x;
    const double norm = y.norm();
    if (norm == 0.0) return 0.0;
    log_norm += std::log(norm);
    x = y / norm;
    if (k >= first) {
      sk += k;
      sl += log_norm;
      skk += double(k) * k;
      skl += double(k) * log_norm;
      ++n;
    }
  }
  const double slope = (n * skl - sk * sl) / (n * skk - sk * sk);
  return std::exp(slope);
}

}  // namespace

EchoStateNetwork::EchoStateNetwork(const EchoStateConfig& config) : config_(config) {
  const auto& c = config_;
  require(c.neurons > 0, "neurons must be positive");
  require(c.input_dim > 0, "input_dim must be positive");
  require(c.pose_dims >= 0 && c.pose_dims <= c.input_dim, "pose_dims must lie in [0, input_dim]");
  require(c.spectral_radius > 0 && c.spectral_radius < 1,
          "spectral_radius must lie in (0, 1) for the echo-state property");
  require(c.leak_rate > 0 && c.leak_rate <= 1, "leak_rate must lie in (0, 1]");
  require(c.input_scaling >= 0 && c.pose_scaling >= 0 && c.bias_scaling >= 0,
          "scalings must not be negative");
  require(c.connections_per_neuron > 0 && c.connections_per_neuron <= c.neurons,
          "connections_per_neuron must lie in [1, neurons]");

  Rng rng(c.seed);
  const int n_features = c.input_dim - c.pose_dims;
  w_in_.resize(c.neurons, c.input_dim);
  for (int r = 0; r < c.neurons; ++r) {
    for (int j = 0; j < c.input_dim; ++j) {
      const double s = j < c.pose_dims ? c.pose_scaling / std::sqrt(double(c.pose_dims))
                                       : c.input_scaling / std::sqrt(double(n_features));
      w_in_(r, j) = float(rng.uniform(-1.0, 1.0) * s);
    }
  }
  bias_.resize(c.neurons);
  for (int r = 0; r < c.neurons; ++r) bias_[r] = float(rng.uniform(-1.0, 1.0) * c.bias_scaling);

  // Sparse recurrent weights: each neuron draws its inputs from distinct random neurons.
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(c.neurons, c.neurons);
  for (int r = 0; r < c.neurons; ++r) {
    int placed = 0;
    while (placed < c.connections_per_neuron) {
      const int j = int(rng.below(std::uint64_t(c.neurons)));
      if (dense(r, j) != 0.0) continue;
      dense(r, j) = rng.normal();
      if (dense(r, j) != 0.0) ++placed;
    }
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(std::size_t(c.neurons) * std::size_t(c.connections_per_neuron));
  for (int r = 0; r < c.neurons; ++r) {
    for (int j = 0; j < c.neurons; ++j) {
      if (dense(r, j) != 0.0) triplets.emplace_back(r, j, dense(r, j));
    }
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor> w(c.neurons, c.neurons);
  w.setFromTriplets(triplets.begin(), triplets.end());
  const double raw_radius = estimate_spectral_radius(w, rng);
  require(raw_radius > 1e-12, "the random reservoir is nilpotent; choose another seed");
  w *= c.spectral_radius / raw_radius;
  radius_ = c.spectral_radius;
  w_ = w.cast<float>();
  x_ = VecF::Zero(c.neurons);
  pre_ = VecF::Zero(c.neurons);
}

void EchoStateNetwork::reset() { x_.setZero(); }

const VecF& EchoStateNetwork::update(const VecF& input) {
  if (input.size() != config_.input_dim) {
    throw std::invalid_argument("echo-state network: input has " + std::to_string(input.size()) +
                                " entries, expected " + std::to_string(config_.input_dim));
  }
  pre_.noalias() = w_in_ * input;
  pre_.noalias() += w_ * x_;
  pre_ += bias_;
  const float a = float(config_.leak_rate);
  x_ = (1.0f - a) * x_ + a * pre_.array().tanh().matrix();
  return x_;
}

}  // namespace cubedagger::vision
