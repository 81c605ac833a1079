#pragma once
// Augmented random search (ARS V2-t, Mania, Guy and Recht 2018) for linear experts: random
// perturbations of the policy's parameters evaluated in pairs (+/-), the best `top` directions
// kept, a step along their reward differences scaled by the rewards' standard deviation, and
// running observation normalisation. Used by cubedagger-sim-ars to train the shipped experts.

#include <cstdint>
#include <functional>
#include <string>

#include "cubedagger/sim/linear_policy.hpp"

namespace cubedagger::sim {

struct ArsOptions {
  int directions = 32;     ///< perturbation directions per iteration (N)
  int top = 8;             ///< best directions used in the update (b <= N)
  double step = 0.02;      ///< step size alpha
  double noise = 0.03;     ///< perturbation scale nu
  std::uint64_t seed = 1;  ///< directions and episode seeds
  int threads = 1;         ///< worker threads, each with its own environment
  double minutes = 0;      ///< wall-clock bound, 0 = none
  int max_iterations = 0;  ///< iteration bound, 0 = none (one of the two bounds must be set)
  int eval_every = 5;      ///< iterations between evaluations of the current policy
  int eval_seeds = 5;      ///< evaluation on episode seeds 0 .. eval_seeds-1 (no perturbation)
};

struct ArsProgress {
  int iteration = 0;
  double minutes = 0;
  long steps = 0;         ///< environment steps so far
  double evaluation = 0;  ///< mean score of the current policy on the evaluation seeds
  bool best = false;      ///< the best evaluation so far
  double top_reward = 0;  ///< best perturbed rollout of this iteration
};

/// Train a linear policy for `task`, starting from `init` (or zeros when it is empty) and
/// return the policy with the best evaluation. `on_evaluation` is called after each evaluation
/// with the progress and the current policy. Throws std::invalid_argument for bad options.
LinearPolicy train_ars(
    const std::string& task, const ArsOptions& options, const LinearPolicy& init = {},
    const std::function<void(const ArsProgress&, const LinearPolicy&)>& on_evaluation = {});

}  // namespace cubedagger::sim
