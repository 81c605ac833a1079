#pragma once
// The robot programs' loop (cubedagger-robot-receiver, cubedagger-scoop-server): it takes every
// datagram as it comes and applies the receiver's rule at least every 2 ms (RobotSide::pump:
// hold the last target after --hold-ms without commands, stop safely after --stop-ms, a
// protective stop latched until the release), and runs the robot's control step at its rate;
// after an overrun the next step comes a period later (no burst). It ends after its duration,
// or when SIGINT or SIGTERM arrived (stop_on_signals).

#include <csignal>
#include <cstdint>
#include <functional>

#include "cubedagger/devices/robot_side.hpp"

namespace cubedagger::devices::link {

class RobotLoop {
 public:
  /// `rate_hz`: the control rate (steps per second, > 0).
  RobotLoop(RobotSide& side, double rate_hz);

  /// After every pump, with the state after it and the time (the side's clock, ns).
  std::function<void(RobotState state, std::int64_t now_ns)> after_pump;
  /// The control step, at the rate (the side's clock, ns): the robot moves and reports.
  std::function<void(std::int64_t now_ns)> control_step;

  /// Runs from now until `duration_s` has passed (0: no end) or `stop` is set (checked at every
  /// pump). The first control step comes at once.
  void run(double duration_s, const volatile std::sig_atomic_t& stop);
  /// Control steps run so far.
  std::int64_t steps() const { return steps_; }

 private:
  void pump(int timeout_ms);

  RobotSide& side_;
  std::int64_t period_ns_;
  std::int64_t steps_ = 0;
};

/// From now on SIGINT and SIGTERM set the flag returned (and do nothing else): the robot
/// programs end their loop on either, and write their summary.
const volatile std::sig_atomic_t& stop_on_signals();

}  // namespace cubedagger::devices::link
