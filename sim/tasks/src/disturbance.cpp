#include "cubedagger/sim/disturbance.hpp"

#include <stdexcept>
#include <string>

namespace cubedagger::sim {
namespace {
void check_probability(double probability) {
  if (!(probability >= 0.0 && probability <= 1.0)) {
    throw std::invalid_argument("disturbance probability must lie in [0, 1], got " +
                                std::to_string(probability));
  }
}
}  // namespace

int apply_disturbance(Vec& action, double scale, Rng& rng, double probability,
                      DisturbanceMode mode) {
  check_probability(probability);
  if (!(scale >= 0.0)) {
    throw std::invalid_argument("disturbance scale must be >= 0, got " + std::to_string(scale));
  }
  int replaced = 0;
  for (Eigen::Index i = 0; i < action.size(); ++i) {
    if (rng.uniform() < probability) {
      const double u = rng.uniform(-scale, scale);
      action[i] = mode == DisturbanceMode::kAdd ? action[i] + u : u;
      ++replaced;
    }
  }
  return replaced;
}

int apply_disturbance(Vec& action, const Vec& scale, Rng& rng, double probability,
                      DisturbanceMode mode) {
  check_probability(probability);
  if (scale.size() != action.size()) {
    throw std::invalid_argument("disturbance scale has " + std::to_string(scale.size()) +
                                " entries, the action " + std::to_string(action.size()));
  }
  if (scale.size() > 0 && !(scale.minCoeff() >= 0.0)) {
    throw std::invalid_argument("disturbance scales must be >= 0");
  }
  int replaced = 0;
  for (Eigen::Index i = 0; i < action.size(); ++i) {
    if (rng.uniform() < probability) {
      const double u = rng.uniform(-scale[i], scale[i]);
      action[i] = mode == DisturbanceMode::kAdd ? action[i] + u : u;
      ++replaced;
    }
  }
  return replaced;
}

}  // namespace cubedagger::sim
