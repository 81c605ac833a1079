// SimulatedOperator: a person deflecting a spring-return puck toward the expert's target.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "cubedagger/teachers/simulated_human.hpp"

namespace cubedagger::teachers {
namespace {

bool finite_nonnegative(double v) { return v >= 0.0 && std::isfinite(v); }

}  // namespace

SimulatedOperator::SimulatedOperator(std::shared_ptr<Expert> expert, int action_dim,
                                     SimulatedOperatorOptions options)
    : expert_(std::move(expert)), action_dim_(action_dim), options_(options), rng_(options.seed) {
  if (!expert_) throw std::invalid_argument("SimulatedOperator needs an expert (got none)");
  if (action_dim_ < 1 || action_dim_ > 6)
    throw std::invalid_argument("SimulatedOperator drives a six-axis puck: action_dim " +
                                std::to_string(action_dim_) + " is not in 1..6");
  if (!finite_nonnegative(options_.reaction_delay_ms) || !finite_nonnegative(options_.noise_std) ||
      !finite_nonnegative(options_.gain) || !finite_nonnegative(options_.dead_band) ||
      !(options_.control_period_s > 0.0))
    throw std::invalid_argument(
        "SimulatedOperator: reaction_delay_ms, noise_std, gain and dead_band must be finite and "
        ">= 0, control_period_s > 0");
  delay_ticks_ = static_cast<std::size_t>(
      std::lround(options_.reaction_delay_ms * 1e-3 / options_.control_period_s));
  intent_ = Vec::Zero(action_dim_);
  scratch_ = Vec::Zero(action_dim_);
}

std::string SimulatedOperator::name() const {
  return "simulated operator (" + expert_->name() + ")";
}

void SimulatedOperator::start() {
  std::lock_guard<std::mutex> lock(mutex_);
  started_ = true;
}

void SimulatedOperator::stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  started_ = false;
  pending_.clear();
  visible_ = {};
}

void SimulatedOperator::reset() {
  expert_->reset();
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.clear();
  visible_ = {};
}

void SimulatedOperator::observe(const VecF& observation, const Vec& driven_target) {
  expert_->act(observation, scratch_);
  std::lock_guard<std::mutex> lock(mutex_);
  intent_ = scratch_;
  std::array<double, 6> u{};
  for (int i = 0; i < action_dim_ && i < driven_target.size(); ++i) {
    const double gap = scratch_[i] - driven_target[i];
    const double seen = std::abs(gap) < options_.dead_band ? 0.0 : gap;
    const double noise = options_.noise_std > 0 ? options_.noise_std * rng_.normal() : 0.0;
    u[std::size_t(i)] = std::clamp(options_.gain * seen + (seen != 0.0 ? noise : 0.0), -1.0, 1.0);
  }
  pending_.push_back(u);
  while (pending_.size() > delay_ticks_) {
    visible_ = pending_.front();
    pending_.pop_front();
  }
  ++events_;
}

Vec SimulatedOperator::intent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return intent_;
}

devices::InputState SimulatedOperator::latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  devices::InputState s;
  s.connected = started_;
  s.axes = visible_;
  s.events = events_;
  s.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                   std::chrono::steady_clock::now().time_since_epoch())
                   .count();
  return s;
}

devices::DeviceStatus SimulatedOperator::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) return {devices::Health::kConnecting, "simulated operator not started"};
  return {devices::Health::kOk, "simulated operator: rate control with a " +
                                    std::to_string(static_cast<int>(options_.reaction_delay_ms)) +
                                    " ms reaction delay"};
}

}  // namespace cubedagger::teachers
