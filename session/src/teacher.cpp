#include "cubedagger/session/teacher.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cubedagger::session {

SimulatedExpertTeacher::SimulatedExpertTeacher(std::unique_ptr<Expert> expert)
    : expert_(std::move(expert)) {
  if (!expert_) throw std::invalid_argument("SimulatedExpertTeacher: no expert given");
}

std::string SimulatedExpertTeacher::name() const {
  return "simulated expert (" + expert_->name() + ")";
}

void SimulatedExpertTeacher::reset() { expert_->reset(); }

bool SimulatedExpertTeacher::act(const VecF& observation, Vec& action, bool& gate) {
  expert_->act(observation, action);
  gate = true;  // a simulated expert always wants control (HG-DAgger then behaves like BC)
  return true;
}

devices::DeviceStatus SimulatedExpertTeacher::status() const {
  return {devices::Health::kOk, "simulated expert"};
}

AxisMap AxisMap::identity(int action_dim) {
  if (action_dim < 1 || action_dim > 6) {
    throw std::invalid_argument("a six-axis input device cannot drive a task with " +
                                std::to_string(action_dim) +
                                " action dimensions: choose the simulated expert as the teacher");
  }
  AxisMap m;
  for (int i = 0; i < action_dim; ++i) {
    m.axis.push_back(i);
    m.gain.push_back(1.0);
  }
  return m;
}

AxisMap AxisMap::rate_speed(const std::vector<double>& speed,
                            const std::vector<double>& max_rate_per_s) {
  if (speed.size() != max_rate_per_s.size())
    throw std::invalid_argument("rate speeds: " + std::to_string(speed.size()) + " speeds for " +
                                std::to_string(max_rate_per_s.size()) + " action dimensions");
  AxisMap m = identity(static_cast<int>(speed.size()));
  for (std::size_t i = 0; i < speed.size(); ++i) {
    if (!(speed[i] >= 0) || !std::isfinite(speed[i]) || !(max_rate_per_s[i] > 0) ||
        !std::isfinite(max_rate_per_s[i]))
      throw std::invalid_argument(
          "rate speeds: the speed must be finite and >= 0 and the robot's limit finite and > 0 "
          "(units per second)");
    m.gain[i] = speed[i] / max_rate_per_s[i];
  }
  return m;
}

DeviceTeacher::DeviceTeacher(std::shared_ptr<devices::InputDevice> device, AxisMap map)
    : device_(std::move(device)), map_(std::move(map)) {
  if (!device_) throw std::invalid_argument("DeviceTeacher: no input device given");
  if (map_.axis.size() != map_.gain.size()) {
    throw std::invalid_argument("DeviceTeacher: the axis map has " +
                                std::to_string(map_.axis.size()) + " axes but " +
                                std::to_string(map_.gain.size()) + " gains");
  }
  for (int a : map_.axis) {
    if (a < 0 || a > 5) {
      throw std::invalid_argument("DeviceTeacher: axis " + std::to_string(a) +
                                  " does not exist (a six-axis device has axes 0..5)");
    }
  }
}

std::string DeviceTeacher::name() const { return device_->name(); }
void DeviceTeacher::start() { device_->start(); }
void DeviceTeacher::stop() { device_->stop(); }

bool DeviceTeacher::act(const VecF& /*observation*/, Vec& action, bool& gate) {
  const devices::InputState in = device_->latest();
  gate = (in.buttons >> map_.gate_button) & 1u;
  if (!in.connected || !in.deadman_ok ||
      action.size() != static_cast<Eigen::Index>(map_.axis.size())) {
    action.setZero();
    return false;
  }
  for (std::size_t i = 0; i < map_.axis.size(); ++i) {
    const double v = map_.gain[i] * in.axes[static_cast<std::size_t>(map_.axis[i])];
    action[static_cast<Eigen::Index>(i)] = std::clamp(v, -1.0, 1.0);
  }
  return true;
}

devices::DeviceStatus DeviceTeacher::status() const { return device_->status(); }
bool DeviceTeacher::present() const {
  const devices::InputState in = device_->latest();
  return in.connected && in.deadman_ok;
}
std::optional<devices::InputState> DeviceTeacher::input() const { return device_->latest(); }

const char* to_string(RateOrigin o) { return o == RateOrigin::kOwn ? "own" : "executed"; }

RateOrigin rate_origin_from_string(const std::string& name) {
  if (name == "own") return RateOrigin::kOwn;
  if (name == "executed") return RateOrigin::kExecuted;
  throw std::invalid_argument("unknown rate origin '" + name +
                              "': choose 'own' (the teacher's target integrates on its own) or "
                              "'executed' (from the last executed action)");
}

RateTeacher::RateTeacher(std::shared_ptr<devices::InputDevice> device, AxisMap map,
                         RateControl rate)
    : device_(std::move(device)), map_(std::move(map)), rate_(std::move(rate)) {
  if (!device_) throw std::invalid_argument("RateTeacher: no input device given");
  if (map_.axis.size() != map_.gain.size() || map_.axis.empty())
    throw std::invalid_argument("RateTeacher: the axis map needs one gain per axis");
  for (int a : map_.axis) {
    if (a < 0 || a > 5)
      throw std::invalid_argument("RateTeacher: axis " + std::to_string(a) +
                                  " does not exist (a six-axis device has axes 0..5)");
  }
  const std::size_t dims = map_.axis.size();
  if (rate_.speed.size() == 1) rate_.speed.assign(dims, rate_.speed[0]);
  if (rate_.speed.size() != dims)
    throw std::invalid_argument("RateTeacher: " + std::to_string(rate_.speed.size()) +
                                " speeds for " + std::to_string(dims) + " action dimensions");
  for (double v : rate_.speed) {
    if (!(v >= 0) || !std::isfinite(v))
      throw std::invalid_argument("RateTeacher: the speed must be finite and >= 0 (units/s)");
  }
  if (!(rate_.period_s > 0)) throw std::invalid_argument("RateTeacher: the period must be > 0");
  target_.setZero(static_cast<Eigen::Index>(dims));
}

std::string RateTeacher::name() const { return device_->name() + " (rate control)"; }
void RateTeacher::start() { device_->start(); }
void RateTeacher::stop() { device_->stop(); }
devices::DeviceStatus RateTeacher::status() const { return device_->status(); }
bool RateTeacher::present() const {
  const devices::InputState in = device_->latest();
  return in.connected && in.deadman_ok;
}
std::optional<devices::InputState> RateTeacher::input() const { return device_->latest(); }

void RateTeacher::set_before_act(std::function<void(const VecF&, const Vec&)> hook) {
  before_act_ = std::move(hook);
}

void RateTeacher::observe_command(const Vec& command, bool restart) {
  if (command.size() != target_.size()) return;
  if (restart || !have_target_ || rate_.origin == RateOrigin::kExecuted) {
    target_ = command.cwiseMax(-1.0).cwiseMin(1.0);
    have_target_ = true;
  }
}

bool RateTeacher::act(const VecF& observation, Vec& action, bool& gate) {
  if (before_act_) before_act_(observation, target_);
  const devices::InputState in = device_->latest();
  gate = (in.buttons >> map_.gate_button) & 1u;
  if (!in.connected || !in.deadman_ok || action.size() != target_.size() || !have_target_) {
    return false;
  }
  for (Eigen::Index i = 0; i < target_.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double u =
        std::clamp(map_.gain[k] * in.axes[static_cast<std::size_t>(map_.axis[k])], -1.0, 1.0);
    target_[i] = std::clamp(target_[i] + rate_.speed[k] * rate_.period_s * u, -1.0, 1.0);
  }
  action = target_;
  return true;
}

}  // namespace cubedagger::session
