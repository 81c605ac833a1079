// SimulatedHuman: an expert replayed with a reaction delay and Gaussian noise.

#include "cubedagger/teachers/simulated_human.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace cubedagger::teachers {

SimulatedHuman::SimulatedHuman(std::shared_ptr<Expert> expert, int action_dim,
                               SimulatedHumanOptions options)
    : expert_(std::move(expert)), action_dim_(action_dim), options_(options), rng_(options.seed) {
  if (!expert_) throw std::invalid_argument("SimulatedHuman needs an expert (got none)");
  if (action_dim_ < 1)
    throw std::invalid_argument("SimulatedHuman: action_dim is " + std::to_string(action_dim_) +
                                ", it must be at least 1");
  if (!(options_.reaction_delay_ms >= 0.0) || !std::isfinite(options_.reaction_delay_ms))
    throw std::invalid_argument("SimulatedHuman: reaction_delay_ms must be a finite value >= 0");
  if (!(options_.noise_std >= 0.0) || !std::isfinite(options_.noise_std))
    throw std::invalid_argument("SimulatedHuman: noise_std must be a finite value >= 0");
  if (options_.clock == SimulatedHumanOptions::Clock::kManual && !(options_.control_period_s > 0.0))
    throw std::invalid_argument("SimulatedHuman: control_period_s must be > 0");
  visible_ = Vec::Zero(action_dim_);
  scratch_ = Vec::Zero(action_dim_);
}

std::string SimulatedHuman::name() const { return "simulated human (" + expert_->name() + ")"; }

void SimulatedHuman::start() {
  std::lock_guard<std::mutex> lock(mutex_);
  started_ = true;
}

void SimulatedHuman::stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  started_ = false;
  pending_.clear();
  visible_.setZero();
  visible_time_s_ = -1;
}

double SimulatedHuman::now_s() const {
  if (options_.clock == SimulatedHumanOptions::Clock::kManual) return manual_time_s_;
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

namespace {
// Small tolerance so that a delay that is an exact multiple of the manual step is not lost to
// rounding of the accumulated time.
constexpr double kReleaseTolerance_s = 1e-9;
}  // namespace

int SimulatedHumanOptions::delay_in_periods(double period_s) const {
  return std::max(0, int(std::ceil((reaction_delay_ms * 1e-3 - kReleaseTolerance_s) / period_s)));
}

void SimulatedHuman::release_due_locked(double now) const {
  const double delay_s = options_.reaction_delay_ms * 1e-3;
  while (!pending_.empty() && pending_.front().time_s + delay_s <= now + kReleaseTolerance_s) {
    visible_ = pending_.front().action;
    visible_time_s_ = pending_.front().time_s;
    ++released_;
    pending_.pop_front();
  }
}

void SimulatedHuman::observe(const VecF& observation) {
  double t = 0.0;
  if (options_.clock == SimulatedHumanOptions::Clock::kManual) {
    std::lock_guard<std::mutex> lock(mutex_);
    t = observed_ ? manual_time_s_ + options_.control_period_s : 0.0;
  }
  observe(observation, t);
}

void SimulatedHuman::observe(const VecF& observation, double time_s) {
  scratch_.setZero(action_dim_);
  expert_->act(observation, scratch_);
  if (scratch_.size() != action_dim_)
    throw std::runtime_error("SimulatedHuman: expert '" + expert_->name() + "' returned " +
                             std::to_string(scratch_.size()) + " action dimensions, expected " +
                             std::to_string(action_dim_));
  std::lock_guard<std::mutex> lock(mutex_);
  if (options_.clock == SimulatedHumanOptions::Clock::kManual) manual_time_s_ = time_s;
  observed_ = true;
  const double t = now_s();
  Pending p{t, scratch_};
  for (int i = 0; i < action_dim_; ++i) {
    const double n = rng_.normal() * options_.noise_std;
    p.action[i] = std::clamp(p.action[i] + n, -1.0, 1.0);
  }
  pending_.push_back(std::move(p));
  release_due_locked(t);
}

void SimulatedHuman::reset() {
  expert_->reset();
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.clear();
  visible_.setZero();
  visible_time_s_ = -1;
}

devices::InputState SimulatedHuman::latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  release_due_locked(now_s());
  devices::InputState s;
  s.connected = started_;
  s.deadman_ok = true;
  if (started_) {
    const int n = std::min(action_dim_, 6);
    for (int i = 0; i < n; ++i) s.axes[i] = visible_[i];
  }
  s.events = released_;
  s.stamp_ns = visible_time_s_ < 0 ? 0 : static_cast<std::int64_t>(visible_time_s_ * 1e9);
  return s;
}

devices::DeviceStatus SimulatedHuman::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) return {devices::Health::kConnecting, "simulated human not started"};
  return {devices::Health::kOk, "simulated human replaying expert '" + expert_->name() + "'"};
}

Vec SimulatedHuman::last_action() const {
  std::lock_guard<std::mutex> lock(mutex_);
  release_due_locked(now_s());
  return visible_;
}

double SimulatedHuman::last_observation_time_s() const {
  std::lock_guard<std::mutex> lock(mutex_);
  release_due_locked(now_s());
  return visible_time_s_;
}

}  // namespace cubedagger::teachers
