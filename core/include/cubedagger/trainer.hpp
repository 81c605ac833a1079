#pragma once
// Losses and backpropagation of the ensemble: the BC negative log-likelihood, the controlled
// ensemble-uncertainty regulariser (C1) and the losses of the lambda and delta heads.

#include <cstdint>
#include <memory>

#include "cubedagger/optimizer.hpp"
#include "cubedagger/policy.hpp"

namespace cubedagger {

struct LossConfig {
  bool controlled = false;      ///< add -sum_i lambda_i g_i (C1, C2, C3)
  double sigma_bar = 0.1;       ///< threshold of the ensemble uncertainty
  double eps = 1e-3;            ///< epsilon of the constraint ln(2 eps) <= g <= ln(1 + eps)
  double e_bar_fraction = 0.1;  ///< e_bar = fraction * D
  /// The paper trains every parameter with AdaTerm's default configuration: the lambda and
  /// delta heads learn at the policy's rate (scale 1, the default).
  static constexpr double kPaperMultiplierLrScale = 1.0;
  /// Departure kept as an option: the heads at 0.01 times the policy's rate. The multiplier is
  /// an integrator of the constraint error; on a synthetic expert where BC leaves most training
  /// states above the band, 0.01 kept 0.046-0.094 more (state, dimension) pairs inside it than
  /// BC, 0.1 hardly more and 1 none (|lambda| ~ 150 drowns the NLL; docs/performance.md,
  /// "Training behaviour"). Its effect on the study is measured in docs/results.md.
  static constexpr double kSlowMultiplierLrScale = 0.01;
  /// Learning rate of the lambda and delta heads relative to the policy's.
  double multiplier_lr_scale = kPaperMultiplierLrScale;
  /// beta of the beta-NLL (Seitzer et al., 2022): each sample's NLL gradient is scaled by its
  /// sigma^(2 beta), held constant. 0 is the plain Gaussian NLL (the paper's); 1 gives the means
  /// the gradient of a squared error, so that rows the heads fit with a tiny sigma (a teacher
  /// holding still) no longer outweigh the hard rows by 1/sigma^2 (docs/learning.md).
  double nll_beta = 0;
  /// D = ln(1 + eps) - ln(2 eps)
  double domain() const;
};

/// Mean over the batch of the loss terms of the last update.
struct TrainStats {
  double nll = 0;         ///< -sum_k ln pi_k(a|s)
  double constraint = 0;  ///< -sum_i lambda_i g_i (0 when not controlled)
  double lambda_loss = 0;
  double delta_loss = 0;
  double g_mean = 0;     ///< mean over batch and dimensions of g_i
  double violation = 0;  ///< fraction of (sample, dimension) with g outside [ln 2eps, ln(1+eps)]
  std::int64_t samples = 0;
};

/// Owns the optimiser of one policy and applies mini-batch updates to it.
class PolicyTrainer {
 public:
  PolicyTrainer(EnsemblePolicy& policy, const OptimizerConfig& opt, const LossConfig& loss);
  ~PolicyTrainer();
  PolicyTrainer(const PolicyTrainer&) = delete;
  PolicyTrainer& operator=(const PolicyTrainer&) = delete;

  /// One update on a batch: `states` is B x |S|, `actions` B x |A| (expert actions). The
  /// policy group (trunk and K heads) and the multiplier group (lambda and delta heads) have one
  /// optimiser each, of the same kind and configuration except the multiplier group's learning
  /// rate (lr * multiplier_lr_scale); optimizer() presents both as one. When the
  /// loss is not finite the step is skipped (parameters unchanged) and the returned statistics
  /// carry the non-finite value. Allocates nothing while the batch size stays the same.
  /// Throws std::invalid_argument when the batch shapes do not match the policy.
  TrainStats update(const MatF& states, const MatF& actions);

  /// Loss and gradient without updating (for finite-difference checks). The gradient has
  /// parameter_count() entries in the order of EnsemblePolicy::layers() (weight then bias).
  /// The returned loss is nll + constraint + lambda_loss + delta_loss. The gradient is the one
  /// each group descends: trunk and K heads get d(nll + constraint) with lambda held constant
  /// (the lambda and delta heads stop their gradient into the trunk); the lambda head gets
  /// d(-lambda e) with e constant; the delta head d(delta c) with c = sign(e) or lambda constant.
  /// Without `controlled` the lambda and delta heads get a zero gradient.
  double loss_and_gradient(const MatF& states, const MatF& actions, VecF* gradient);

  /// Statistics of the last update() or loss_and_gradient() call.
  const TrainStats& last_stats() const;
  const LossConfig& loss_config() const { return loss_; }
  Optimizer& optimizer() { return *optimizer_; }
  EnsemblePolicy& policy() { return policy_; }

 private:
  struct Impl;
  EnsemblePolicy& policy_;
  LossConfig loss_;
  std::unique_ptr<Optimizer> optimizer_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cubedagger
