#pragma once
// The link options the robot programs share (cubedagger-robot-receiver, cubedagger-scoop-server):
// port, address, key file or --insecure, the hold and stop times, the profile or the limits, and
// the log. Each program declares them on its command line with its own help and reads their
// values into LinkArguments; robot_side_setup() checks them together, reads the key and the
// profile, and makes the robot side's options (docs/devices.md, "Robot side").

#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>

#include "cubedagger/devices/robot_profile.hpp"
#include "cubedagger/devices/robot_side.hpp"

namespace cubedagger::devices::link {

/// The link options' values as the command line gave them (typed and range-checked there).
struct LinkArguments {
  int port = 0;                         ///< --port (0: any free port)
  std::string bind = "127.0.0.1";       ///< --bind
  bool insecure = false;                ///< --insecure
  std::optional<std::string> key_file;  ///< --key-file
  double hold_ms = 100;                 ///< --hold-ms
  double stop_ms = 500;                 ///< --stop-ms
  std::optional<std::string> profile;   ///< --profile
  std::optional<std::string> limits;    ///< --limits
};

/// A mistake in the link options (the program's usage error: exit status 2), naming the option
/// and the fix.
class LinkUsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct RobotSideSetup {
  RobotSideOptions side;                ///< its `log` still unset
  std::optional<RobotProfile> profile;  ///< read from --profile
};

/// Checks the link options (0 < --hold-ms < --stop-ms; --profile or --limits; --key-file or
/// --insecure, the latter on the loopback only) and reads the profile and the key, in that
/// order. Throws LinkUsageError for a mistake in the options, std::runtime_error naming the file
/// and the fix for a key or profile that cannot be used (exit status 1).
RobotSideSetup robot_side_setup(const LinkArguments& arguments);

/// "L0,..,L5,U0,..,U5": 12 comma-separated numbers (C locale, as std::from_chars reads them; a
/// leading '+' is taken), the lower bounds of x y z rx ry rz (m, rad), then the upper ones.
/// Throws LinkUsageError naming --limits unless there are exactly 12 and lower < upper.
TargetLimits parse_limits(const std::string& text);

/// The robot side's log: "" none, "-" standard output, else the file (created); line-buffered,
/// so that it reads in whole lines while the program runs. Throws std::runtime_error ("cannot write
/// the log PATH: ...").
class RobotLog {
 public:
  explicit RobotLog(const std::string& path);
  ~RobotLog();
  RobotLog(const RobotLog&) = delete;
  RobotLog& operator=(const RobotLog&) = delete;
  FILE* file() const { return file_; }

 private:
  FILE* file_ = nullptr;
};

}  // namespace cubedagger::devices::link
