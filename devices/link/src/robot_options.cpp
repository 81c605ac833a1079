// The robot programs' link options and their log (robot_options.hpp).

#include "cubedagger/devices/robot_options.hpp"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace cubedagger::devices::link {
namespace {

// A whole string as a number in the C locale; a leading '+' is taken (strtod takes it,
// std::from_chars does not).
bool parse_number(const std::string& text, double& out) {
  const char* b = text.data();
  const char* e = b + text.size();
  if (b != e && *b == '+') ++b;
  if (b == e || *b == '+' || (*b == '-' && b != text.data())) return false;
  const auto [p, ec] = std::from_chars(b, e, out, std::chars_format::general);
  return ec == std::errc() && p == e;
}

// Runs `check`, turning its std::invalid_argument into a LinkUsageError.
template <class Check>
void as_usage(Check check) {
  try {
    check();
  } catch (const LinkUsageError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw LinkUsageError(e.what());
  }
}

}  // namespace

TargetLimits parse_limits(const std::string& text) {
  std::vector<double> v;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    double x = 0;
    if (!parse_number(text.substr(start, comma - start), x) || v.size() == 12) {
      v.clear();
      break;
    }
    v.push_back(x);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (v.size() != 12)
    throw LinkUsageError("--limits needs 12 comma-separated numbers, got '" + text + "'");
  TargetLimits limits;
  for (std::size_t i = 0; i < 6; ++i) {
    limits.lower[i] = v[i];
    limits.upper[i] = v[i + 6];
  }
  as_usage([&] { limits.validate(); });
  return limits;
}

RobotSideSetup robot_side_setup(const LinkArguments& a) {
  RobotSideSetup s;
  s.side.port = a.port;
  s.side.bind = a.bind;
  s.side.rule.hold_after_ms = a.hold_ms;
  s.side.rule.stop_after_ms = a.stop_ms;
  if (!(a.hold_ms > 0) || !(a.stop_ms > a.hold_ms))
    throw LinkUsageError("need 0 < --hold-ms < --stop-ms");
  if (a.profile) {
    if (a.limits)
      throw LinkUsageError(
          "--profile and --limits exclude each other: the profile's workspace is the limits");
    s.profile = RobotProfile::load(*a.profile);  // runtime_error naming the fix
    s.profile->apply(s.side.rule);
  }
  if (a.limits) s.side.rule.limits = parse_limits(*a.limits);
  s.side.insecure = a.insecure;
  if (a.key_file) {
    if (a.insecure)
      throw LinkUsageError("--insecure and --key-file exclude each other: choose one");
    s.side.key = LinkKey::load(*a.key_file);  // runtime_error naming the fix
  }
  as_usage([&] { check_robot_side_options(s.side); });
  return s;
}

RobotLog::RobotLog(const std::string& path) {
  if (path.empty()) return;
  file_ = path == "-" ? stdout : std::fopen(path.c_str(), "w");
  if (!file_)
    throw std::runtime_error("cannot write the log " + path + ": " + std::strerror(errno));
  std::setvbuf(file_, nullptr, _IOLBF, 0);
}

RobotLog::~RobotLog() {
  if (file_ && file_ != stdout) std::fclose(file_);
}

}  // namespace cubedagger::devices::link
