#pragma once
// The scooping server's target handling, apart from its camera streaming: what the robot does
// with the link's state at each 30 Hz control step (track the newest target, hold the last one,
// or stand where it stopped), its measured pose reported back, and its episodes: after a safe
// stop, the next command starts a new one with the balls set out again (seed + episode).

#include <cstdint>
#include <cstdio>
#include <string>

#include "cubedagger/devices/robot_side.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::robot_server {

/// The measured torso pose, "x,y,z,rx,ry,rz" (m, rad), as the log reports it.
std::string pose_text(const scoop::ScoopRobot& robot);

class ScoopControl {
 public:
  /// Sets out the first episode (`seed`) and adds the measured pose to the side's state lines;
  /// `log` (nullptr: none) gets one line per episode.
  ScoopControl(scoop::ScoopRobot& robot, devices::link::RobotSide& side, FILE* log,
               std::uint64_t seed);

  /// One control step: track the newest target, hold the last one, or stand where stopped; then
  /// report the measured pose.
  void step();

  std::int64_t steps() const { return steps_; }
  std::int64_t episodes() const { return episode_ + 1; }

 private:
  void on_state(devices::link::RobotState to, std::int64_t t);
  void next_episode(std::int64_t t);

  scoop::ScoopRobot& robot_;
  devices::link::RobotSide& side_;
  FILE* log_;
  std::uint64_t seed_;
  VecF obs_;
  Vec hold_;
  std::int64_t episode_ = 0, steps_ = 0, episode_steps_ = 0;
  bool stopped_since_episode_ = false;
};

}  // namespace cubedagger::robot_server
