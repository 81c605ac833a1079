// The scooping server's target handling (scoop_control.hpp).

#include "scoop_control.hpp"

#include <array>
#include <exception>

namespace cubedagger::robot_server {

using devices::link::RobotState;

namespace {

std::array<double, 6> pose_array(const Vec& v) {
  std::array<double, 6> a{};
  for (int i = 0; i < 6; ++i) a[std::size_t(i)] = v[i];
  return a;
}

}  // namespace

std::string pose_text(const scoop::ScoopRobot& robot) {
  const Vec p = robot.torso_pose();
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", p[0], p[1], p[2], p[3], p[4],
                p[5]);
  return buf;
}

ScoopControl::ScoopControl(scoop::ScoopRobot& robot, devices::link::RobotSide& side, FILE* log,
                           std::uint64_t seed)
    : robot_(robot), side_(side), log_(log), seed_(seed) {
  robot_.reset(seed_, obs_);
  hold_ = robot_.to_normalised(robot_.torso_pose());
  side_.state_note = [this] { return " pose=" + pose_text(robot_); };
  side_.on_state = [this](RobotState, RobotState to, std::int64_t t) { on_state(to, t); };
}

void ScoopControl::step() {
  const RobotState state = side_.logic().state();
  const bool stand = side_.logic().standing() || state == RobotState::kWaiting ||
                     state == RobotState::kStopped || state == RobotState::kProtectiveStop;
  Vec action = hold_;
  if (!stand) {
    const auto& target = side_.logic().commanded();
    Vec physical(scoop::kPoseDim);
    for (int i = 0; i < scoop::kPoseDim; ++i) physical[i] = target[std::size_t(i)];
    action = robot_.to_normalised(physical);
  }
  try {
    robot_.step(action.cwiseMax(-1.0).cwiseMin(1.0), obs_);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cubedagger-scoop-server: %s; the scene starts over\n", e.what());
    robot_.reset(seed_ + std::uint64_t(++episode_), obs_);
  }
  ++steps_;
  if (state == RobotState::kTracking) ++episode_steps_;
  side_.report(pose_array(robot_.torso_pose()), side_.now_ns());
}

void ScoopControl::on_state(RobotState to, std::int64_t t) {
  if (to == RobotState::kStopped || to == RobotState::kProtectiveStop) {
    // A safe stop holds the torso where it is now.
    hold_ = robot_.to_normalised(robot_.torso_pose());
    stopped_since_episode_ = true;
  }
  // Commands again after a stop: the next episode, with the balls set out anew.
  if (to == RobotState::kTracking && stopped_since_episode_ && episode_steps_ > 0) next_episode(t);
}

void ScoopControl::next_episode(std::int64_t t) {
  if (log_)
    std::fprintf(log_, "t_ms=%.3f event=episode index=%lld steps=%lld score=%d\n", side_.t_ms(t),
                 static_cast<long long>(episode_), static_cast<long long>(episode_steps_),
                 robot_.score());
  ++episode_;
  robot_.reset(seed_ + std::uint64_t(episode_), obs_);
  hold_ = robot_.to_normalised(robot_.torso_pose());
  episode_steps_ = 0;
  stopped_since_episode_ = false;
}

}  // namespace cubedagger::robot_server
