#pragma once
// An echo-state network (leaky-integrator reservoir) that gives the visual state a memory of the
// recent frames, as in the paper's real-robot setting (512 neurons).

#include <cstdint>

#include <Eigen/SparseCore>

#include "cubedagger/types.hpp"

namespace cubedagger::vision {

struct EchoStateConfig {
  int neurons = 512;
  int input_dim = 6 + 384;       ///< pose then features
  int pose_dims = 6;             ///< the first pose_dims inputs are scaled by pose_scaling
  double spectral_radius = 0.9;  ///< of the recurrent matrix; < 1 for the echo-state property
  double leak_rate = 0.3;        ///< a in x <- (1 - a) x + a tanh(...), in (0, 1]
  double input_scaling = 1.0;    ///< feature weights ~ U(-1, 1) * input_scaling / sqrt(n_features)
  double pose_scaling = 1.0;     ///< pose weights ~ U(-1, 1) * pose_scaling / sqrt(pose_dims)
  double bias_scaling = 0.1;     ///< bias ~ U(-1, 1) * bias_scaling
  int connections_per_neuron = 10;  ///< nonzero recurrent inputs of each neuron
  std::uint64_t seed = 0xE5E5'0902ull;
};

/// x_{t+1} = (1 - a) x_t + a tanh(W_in u_t + W x_t + b), x_0 = 0. W is sparse with its spectral
/// radius scaled to `spectral_radius`; every weight comes from `seed`, so two networks built from
/// the same configuration are identical. The state stays in [-1, 1].
class EchoStateNetwork {
 public:
  /// Throws std::invalid_argument naming the field for a configuration out of range.
  explicit EchoStateNetwork(const EchoStateConfig& config = {});

  const EchoStateConfig& config() const { return config_; }
  int size() const { return config_.neurons; }
  /// Spectral radius of W as built: W is scaled by spectral_radius over its radius estimated by
  /// power iteration at construction (accurate to about 1e-3).
  double spectral_radius() const { return radius_; }

  /// Start of an episode: the state returns to zero.
  void reset();
  /// One update with input u (input_dim entries); returns the new state.
  const VecF& update(const VecF& input);
  const VecF& state() const { return x_; }
  /// The recurrent matrix W (for inspection and tests).
  const Eigen::SparseMatrix<float, Eigen::RowMajor>& recurrent_weights() const { return w_; }

 private:
  EchoStateConfig config_;
  MatF w_in_;                                      ///< neurons x input_dim
  Eigen::SparseMatrix<float, Eigen::RowMajor> w_;  ///< neurons x neurons
  VecF bias_, x_, pre_;
  double radius_ = 0;
};

}  // namespace cubedagger::vision
