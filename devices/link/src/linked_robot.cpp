#include "cubedagger/devices/linked_robot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace cubedagger::devices::link {
namespace {

std::uint16_t checked_port(int port) {
  if (port < 1 || port > 65535)
    throw std::invalid_argument("robot port " + std::to_string(port) +
                                ": give the UDP port the robot listens on (1 .. 65535)");
  return static_cast<std::uint16_t>(port);
}

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

LinkedRobot::LinkedRobot(LinkedRobotConfig config)
    : config_(std::move(config)),
      sender_(config_.host, checked_port(config_.port),
              config_.key_file.empty() ? devices::link::LinkKey()
                                       : devices::link::LinkKey::load(config_.key_file),
              config_.workspace),
      target_(config_.home) {
  if (!config_.rate_step.empty() && config_.rate_step.size() != 6)
    throw std::invalid_argument("the robot's rate step needs 6 entries, one per pose dimension");
}

LinkedRobot::~LinkedRobot() { send(devices::link::kFlagEndOfStream); }

double LinkedRobot::normalised(int i) const { return normalised_pose(target_, i); }

double LinkedRobot::normalised_pose(const std::array<double, 6>& pose, int i) const {
  const double lo = config_.lower[std::size_t(i)], hi = config_.upper[std::size_t(i)];
  return hi > lo ? 2.0 * (pose[std::size_t(i)] - lo) / (hi - lo) - 1.0 : 0.0;
}

void LinkedRobot::observe(VecF& observation) const {
  observation.resize(6);
  const auto report = config_.observe_measured ? sender_.report() : std::nullopt;
  for (int i = 0; i < 6; ++i)
    observation[i] = float(report ? normalised_pose(report->packet.pose, i) : normalised(i));
}

void LinkedRobot::hold_action(Vec& action) const {
  action.resize(6);
  const auto report = sender_.report();
  for (int i = 0; i < 6; ++i)
    action[i] = !action_is_target() ? 0.0
                : report            ? normalised_pose(report->packet.pose, i)
                                    : normalised(i);
}

Environment::StepResult LinkedRobot::hold(HoldKind kind, const Vec& action, VecF& observation) {
  (void)action;  // the robot knows where it is better than the last target says
  if (kind == HoldKind::kStop) {
    // The robot latches the stop; once the loop leaves it (the operator released it), the
    // release goes out until the robot reports it took it.
    release_pending_ = true;
    home_requested_.store(false);
    send(devices::link::kFlagProtectiveStop);
  } else if (!releasing() && !step_home()) {
    send(devices::link::kFlagHold);
  }
  observe(observation);
  return {};
}

bool LinkedRobot::releasing() {
  if (!release_pending_) return false;
  const auto report = sender_.report();
  if (report && report->received_ns > release_sent_ns_ && release_sent_ns_ != 0 &&
      report->packet.state != devices::link::RobotState::kProtectiveStop) {
    release_pending_ = false;
    release_sent_ns_ = 0;
    return false;
  }
  send(devices::link::kFlagRelease | devices::link::kFlagHold);
  if (release_sent_ns_ == 0) release_sent_ns_ = steady_ns();
  return true;
}

bool LinkedRobot::step_home() {
  if (!home_requested_.load()) return false;
  const auto report = sender_.report();
  if (!report) return false;  // not heard yet: hold
  rebase(*report);
  bool arrived = true;
  for (std::size_t i = 0; i < 6; ++i) {
    const double step = std::min(kStepShare * config_.max_step[i],
                                 config_.home_speed[i] * config_.control_period_s);
    target_[i] = std::clamp(config_.home[i], target_[i] - step, target_[i] + step);
    if (std::abs(target_[i] - config_.home[i]) > 1e-9) arrived = false;
  }
  send(0);
  if (arrived) home_requested_.store(false);
  return true;
}

void LinkedRobot::rebase(const devices::link::RobotReport& report) {
  // A robot that stands (before its first target, after a stop) moves on from where it is; one
  // that holds while it is sent targets refused them (a step too far after lost datagrams): it
  // too goes on from where it is measured.
  const auto& p = report.packet;
  const std::int64_t since = targets_since_ns_.load();
  const bool refusing = p.state == devices::link::RobotState::kHolding && since != 0 &&
                        double(report.received_ns - since) > 3e9 * config_.control_period_s;
  if (p.standing || refusing) target_ = p.pose;
}

void LinkedRobot::send(std::uint16_t flags) {
  if (flags != 0)
    targets_since_ns_.store(0);
  else if (targets_since_ns_.load() == 0)
    targets_since_ns_.store(steady_ns());
  sender_.send(target_, flags);
  last_flags_.store(flags);
  last_send_ns_.store(steady_ns());
}

devices::DeviceStatus LinkedRobot::status() const {
  devices::DeviceStatus link = sender_.status();
  const std::int64_t last = last_send_ns_.load();
  if (last == 0) return link;  // "sending to robot at ... (nothing sent yet)"
  const double age_ms = double(steady_ns() - last) * 1e-6;
  const std::uint16_t flags = last_flags_.load();
  char age[48];
  std::snprintf(age, sizeof age, "last datagram %.0f ms ago", age_ms);
  std::string what;
  if (flags & devices::link::kFlagEndOfStream) {
    what = "end of stream sent: the robot stopped";
  } else if (age_ms >= 500) {
    what = "nothing sent: by the link's rule the robot stopped (500 ms)";
  } else if (age_ms >= 100) {
    what = "nothing sent: by the link's rule the robot holds (100 ms), stops at 500 ms";
  } else if (flags & devices::link::kFlagProtectiveStop) {
    what = "PROTECTIVE STOP sent: the robot stops where it is";
  } else if (flags & devices::link::kFlagHold) {
    what = "hold sent: the robot holds its last target";
  } else if (age_ms > 2000.0 * config_.control_period_s) {
    what = "tracking, late";
  } else {
    what = "tracking";
  }
  std::string text = what + ", " + age + " (" + std::to_string(sender_.sent()) + " sent)";
  if (home_requested_.load()) text += ", moving home";
  text += "; " + reported();
  if (!link.ok()) return {link.health, link.message + "; " + text};
  return {devices::Health::kOk, "robot at " + sender_.destination() + ": " + text};
}

double LinkedRobot::report_age_s() const {
  const auto report = sender_.report();
  return report ? double(steady_ns() - report->received_ns) * 1e-9 : -1.0;
}

std::string LinkedRobot::reported() const {
  const auto report = sender_.report();
  if (!report) return "no report from the robot yet";
  const auto& p = report->packet;
  const double age_ms = double(steady_ns() - report->received_ns) * 1e-6;
  std::string state;
  switch (p.state) {
    case devices::link::RobotState::kWaiting:
      state = "waiting";
      break;
    case devices::link::RobotState::kTracking:
      state = "following";
      break;
    case devices::link::RobotState::kHolding:
      state = p.standing ? "holding, standing" : "holding";
      break;
    case devices::link::RobotState::kStopped:
      state = "stopped";
      break;
    case devices::link::RobotState::kProtectiveStop:
      state = "PROTECTIVE STOP latched (release to go on)";
      break;
  }
  if (p.follows != 0 && p.follows != sender_.session()) state += ", following another sender";
  char buf[200];
  std::snprintf(buf, sizeof buf, "robot reports %s at x %.3f y %.3f z %.3f m (%.0f ms ago)",
                state.c_str(), p.pose[0], p.pose[1], p.pose[2], age_ms);
  return buf;
}

void LinkedRobot::reset(std::uint64_t seed, VecF& observation) {
  (void)seed;  // the robot's scene is set up on its side
  // The episode starts where the robot is: moving home is an action of its own.
  if (const auto report = sender_.report()) target_ = report->packet.pose;
  observe(observation);
}

Environment::StepResult LinkedRobot::step(const Vec& action, VecF& observation) {
  if (action.size() != 6)
    throw std::invalid_argument("the robot takes 6 action dimensions, got " +
                                std::to_string(action.size()));
  home_requested_.store(false);  // the operator (or the agent) drives now
  if (releasing()) {             // the robot stands until it has taken the release
    observe(observation);
    return {};
  }
  const auto report = sender_.report();
  if (!report) {
    // The robot has not answered yet: it would refuse a target that does not answer its
    // challenge, so hold until it does (status() says why it takes long).
    send(devices::link::kFlagHold);
    observe(observation);
    return {};
  }
  rebase(*report);
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(action[i]))
      throw std::runtime_error("a non-finite action was not sent to the robot");
    double a = std::clamp(action[i], -1.0, 1.0);
    if (!action_is_target())  // a rate: the target moves on from where it is
      a = std::clamp(normalised(i) + a * config_.rate_step[std::size_t(i)], -1.0, 1.0);
    const double lo = config_.lower[std::size_t(i)], hi = config_.upper[std::size_t(i)];
    const double step = kStepShare * config_.max_step[std::size_t(i)];
    const double want = lo + 0.5 * (a + 1.0) * (hi - lo);
    double& t = target_[std::size_t(i)];
    t = std::clamp(std::clamp(want, t - step, t + step), config_.workspace.lower[std::size_t(i)],
                   config_.workspace.upper[std::size_t(i)]);
  }
  // Never blocks: a full socket buffer or a missing receiver shows in status(), the robot side
  // sees the gap and holds.
  send(0);
  observe(observation);
  return {};
}

}  // namespace cubedagger::devices::link
