#pragma once
// Stochastic gradient optimisers over a list of parameter tensors: AdaTerm (the paper's) and Adam.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace cubedagger {

enum class OptimizerKind : std::uint8_t { kAdaTerm = 0, kAdam = 1 };
OptimizerKind optimizer_from_string(const std::string& name);  // throws std::invalid_argument
const char* to_string(OptimizerKind k);

/// AdaTerm's bias correction of the first and second moments.
enum class BiasCorrection : std::uint8_t {
  /// 1 - beta^t, as in the paper and the reference code's default. With v starting at eps^2 the
  /// first gradients look like outliers (D >> 1), tau stays near 0, and the corrected moments are
  /// tiny: the parameters barely move for the first 100-200 updates.
  kStep = 0,
  /// The reference code's `adabias_corr` option (a departure from the paper's default): the
  /// corrections accumulate the step's own tau, c <- c (1 - tau) + tau, so the corrected moments
  /// are averages of what was actually taken in and the first updates have their full size.
  kAdaptive = 1,
};
const char* to_string(BiasCorrection b);
/// "step" or "adaptive"; throws std::invalid_argument naming the known values.
BiasCorrection bias_correction_from_string(const std::string& name);

struct OptimizerConfig {
  OptimizerKind kind = OptimizerKind::kAdaTerm;
  double lr = 1e-3;
  double beta1 = 0.9;  ///< AdaTerm default 0.9 (Adam's usual 0.9)
  double beta2 = 0.9;  ///< AdaTerm default 0.9 (Adam uses 0.999 when kind == kAdam)
  double eps = 1e-5;   ///< AdaTerm default 1e-5 (Adam 1e-8)
  double k_dof = 1.0;  ///< AdaTerm's lower bound of the degrees of freedom; inf gives Adam-like
  double beta_dof = 0.9;
  BiasCorrection bias_correction = BiasCorrection::kStep;  ///< AdaTerm only
  static OptimizerConfig adaterm(double lr = 1e-3);
  static OptimizerConfig adam(double lr = 1e-3);
};

/// One parameter tensor, seen as a flat float array, and its gradient of the same size.
struct ParamView {
  float* value;
  const float* grad;
  Eigen::Index size;
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;
  /// Apply one update to every tensor; the list must be the same (sizes, order) on every call.
  virtual void step(const std::vector<ParamView>& params) = 0;
  virtual std::int64_t steps() const = 0;
  /// Serialise and restore the state (moments, degrees of freedom, step counter).
  virtual std::vector<double> state() const = 0;
  virtual void set_state(
      const std::vector<double>& s) = 0;  // throws std::runtime_error on mismatch
  virtual const OptimizerConfig& config() const = 0;
};

std::unique_ptr<Optimizer> make_optimizer(const OptimizerConfig& config);

}  // namespace cubedagger
