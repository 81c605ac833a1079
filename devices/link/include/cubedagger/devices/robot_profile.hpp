#pragma once
// A real robot's limits in one file, read by both ends of the robot link (docs/devices.md,
// "Robot profile"): its workspace box, speed limits, the largest step between consecutive
// targets, and its home pose. The robot side refuses targets outside the box or too far a step
// and moves no faster than the speed limits; the studio shows the profile in the session dialog,
// keeps its targets inside it and goes home at its speed.
//
//   {
//     "name": "simulated scooping robot",
//     "workspace": {"lower": [-0.6, -1.2, 0.235, -0.3, -0.35, -2.0],
//                   "upper": [1.4, 1.2, 0.55, 0.3, 0.35, 2.0]},
//     "max_speed": [0.6, 0.6, 0.6, 1.5, 1.5, 1.5],
//     "max_step": [0.05, 0.05, 0.05, 0.2, 0.2, 0.2],
//     "home": [0, 0, 0.4, 0, 0, 0]
//   }
// Six numbers per entry: x y z (m, m/s) then rx ry rz (rad, rad/s).

#include <array>
#include <string>

#include "cubedagger/devices/robot_link.hpp"

namespace cubedagger::devices::link {

struct RobotProfile {
  std::string name;
  TargetLimits workspace;
  std::array<double, 6> max_speed{};  ///< m/s, rad/s
  std::array<double, 6> max_step{};   ///< m, rad per datagram
  std::array<double, 6> home{};       ///< m, rad

  /// Reads and checks a profile file. Throws std::runtime_error naming the file, the entry and
  /// the fix (missing file, not JSON, an entry missing, not six finite numbers, a bound crossed,
  /// a speed or step not positive, the home pose outside the workspace).
  static RobotProfile load(const std::string& path);
  /// The same checks on a profile in memory (std::invalid_argument).
  void validate() const;
  /// The robot side's rule with this profile's workspace and largest step.
  void apply(ReceiverLogic::Rule& rule) const;
  /// Several lines for the session dialog: the name, the box, the speeds, the step, home.
  std::string describe() const;
};

}  // namespace cubedagger::devices::link
