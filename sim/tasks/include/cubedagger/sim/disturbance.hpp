#pragma once
// The paper's disturbance for the robustness evaluation (Sec. IV-A): "a uniform random
// disturbance with a probability of 5 % to each action dimension", of maximum intensity the
// task's largest action (1 in normalised units), half of it for the HalfCheetah
// (Environment::disturbance_scale()). Each action dimension is hit independently with
// probability 5 % per step by a uniform value u in [-scale_i, scale_i]. The text does not say
// whether u replaces the action or is added to it: both are implemented (DisturbanceMode) and
// measured (docs/results.md). The environment clips the sum to the action range.

#include <string>

#include "cubedagger/disturbance_mode.hpp"
#include "cubedagger/environment.hpp"
#include "cubedagger/random.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger::sim {

// The mode and its names are the engine's (cubedagger/disturbance_mode.hpp, cubedagger/names.hpp).
using cubedagger::DisturbanceMode;

/// Probability per step and per action dimension that the disturbance replaces the action.
inline constexpr double kDisturbanceProbability = 0.05;

/// Disturb each entry of `action` with probability `probability` by a value u drawn uniformly in
/// [-scale, scale] (replacing it or added to it). Returns how many entries were disturbed. The
/// random draws do not depend on the mode. Throws std::invalid_argument when scale < 0 or
/// probability is outside [0, 1].
int apply_disturbance(Vec& action, double scale, Rng& rng,
                      double probability = kDisturbanceProbability,
                      DisturbanceMode mode = DisturbanceMode::kReplace);

/// Per-dimension scales (scale.size() must equal action.size(), else std::invalid_argument).
int apply_disturbance(Vec& action, const Vec& scale, Rng& rng,
                      double probability = kDisturbanceProbability,
                      DisturbanceMode mode = DisturbanceMode::kReplace);

/// The disturbance of a task: scale = env.disturbance_scale() on every dimension.
inline int apply_disturbance(const Environment& env, Vec& action, Rng& rng,
                             DisturbanceMode mode = DisturbanceMode::kReplace,
                             double probability = kDisturbanceProbability) {
  return apply_disturbance(action, env.disturbance_scale(), rng, probability, mode);
}

}  // namespace cubedagger::sim
