// AR(1) red noise of the candidates, with white noise as its T -> 0 limit.

#include "cubedagger/noise.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cubedagger {

double NoiseConfig::gamma() const {
  if (kind != NoiseKind::kRed || !(time_constant_s > 0)) return 0.0;
  return std::exp(-dt_s / time_constant_s);
}

double NoiseConfig::gain(int heads) {
  if (heads < 1) {
    throw std::invalid_argument("NoiseConfig::gain: heads is " + std::to_string(heads) +
                                " but the ensemble needs K >= 1 heads");
  }
  return 2.0 * std::sqrt(double(heads)) / 3.0;
}

void NoiseConfig::validate() const {
  std::ostringstream err;
  if (kind != NoiseKind::kNone && kind != NoiseKind::kWhite && kind != NoiseKind::kRed)
    err << "kind " << int(kind) << " is unknown (none, white or red); ";
  if (kind == NoiseKind::kRed && !(dt_s > 0 && std::isfinite(dt_s)))
    err << "dt_s is " << dt_s << " but the control period must be a positive number of seconds; ";
  if (std::isnan(time_constant_s))
    err << "time_constant_s is NaN; give T in seconds (the paper uses 3, <= 0 for white noise); ";
  const std::string s = err.str();
  if (!s.empty()) throw std::invalid_argument("Noise configuration: " + s.substr(0, s.size() - 2));
}

ColoredNoise::ColoredNoise(const NoiseConfig& config, int heads, int action_dim, std::uint64_t seed)
    : config_(config), rng_(seed) {
  config_.validate();
  if (heads < 1 || action_dim < 1) {
    std::ostringstream err;
    err << "ColoredNoise: " << heads << " heads x " << action_dim
        << " actions; both must be at least 1";
    throw std::invalid_argument(err.str());
  }
  state_ = Mat::Zero(heads, action_dim);
  gamma_ = config_.gamma();
  innovation_ = std::sqrt(1.0 - gamma_ * gamma_);
}

void ColoredNoise::restart() { fresh_ = true; }

void ColoredNoise::sample(Mat& out) {
  out.resize(state_.rows(), state_.cols());
  if (config_.kind == NoiseKind::kNone) {
    out.setZero();
    return;
  }
  const bool fresh = fresh_ || config_.kind == NoiseKind::kWhite;
  for (Eigen::Index k = 0; k < state_.rows(); ++k) {
    for (Eigen::Index i = 0; i < state_.cols(); ++i) {
      const double n = rng_.normal();
      state_(k, i) = fresh ? n : gamma_ * state_(k, i) + innovation_ * n;
    }
  }
  fresh_ = false;
  out = state_;
}

}  // namespace cubedagger
