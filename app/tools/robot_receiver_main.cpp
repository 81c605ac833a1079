// cubedagger-robot-receiver: the reference robot side of the robot link. It receives the target
// stream, checks every datagram's authentication, logs every datagram, detects gaps, reordering
// and duplicates, applies the rule "hold the last target after 100 ms without commands, safe stop
// after 500 ms", latches a protective stop until the operator's release, and streams the state of
// a model robot back (its pose moves to the target it is given).
//
//   cubedagger-robot-receiver --port P --log FILE (--key-file KEY | --insecure) [--bind ADDR]
//                             [--duration S] [--hold-ms MS] [--stop-ms MS] [--rate HZ]
//                             [--limits L0,..,L5,U0,..,U5]
//   cubedagger-robot-receiver --make-key KEY
//
// It prints "listening on ADDR:PORT" once bound (with --port 0 the kernel picks the port) and a
// summary line at the end (after --duration seconds, SIGINT or SIGTERM). Log lines are
// "t_ms=<receiver time since start> event=<kind> key=value ...".

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "cubedagger/devices/robot_profile.hpp"
#include "cubedagger/devices/robot_side.hpp"
#include "cubedagger/options/options.hpp"

using namespace cubedagger::devices::link;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int receive(const cubedagger::options::ArgParser& p);

bool parse_number(const std::string& s, double& out) {
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return errno == 0 && end != s.c_str() && *end == '\0';
}

bool parse_limits(const std::string& s, TargetLimits& out) {
  std::array<double, 12> v{};
  std::size_t start = 0;
  for (int i = 0; i < 12; ++i) {
    const std::size_t comma = s.find(',', start);
    if ((comma == std::string::npos) != (i == 11)) return false;
    const std::string item =
        s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!parse_number(item, v[std::size_t(i)])) return false;
    start = comma + 1;
  }
  for (std::size_t i = 0; i < 6; ++i) {
    out.lower[i] = v[i];
    out.upper[i] = v[i + 6];
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  cubedagger::options::ArgParser p(
      "cubedagger-robot-receiver",
      "The reference robot side of the robot link: receives the target stream, refuses every\n"
      "datagram not authenticated with the link key, logs every datagram, detects gaps,\n"
      "reordering and duplicates, and holds the last target after --hold-ms without commands,\n"
      "then stops safely after --stop-ms; a protective stop holds until the operator releases\n"
      "it. Streams a model robot's state back at --rate. Prints \"listening on ADDR:PORT\" once\n"
      "bound and a summary line at the end (after --duration, SIGINT or SIGTERM).");
  p.option("port", "P", "UDP port to listen on (0: any free port, printed at start)")
      .option("log", "FILE", "where to write the log ('-' for standard output)")
      .option("key-file", "KEY", "the link key (32 bytes, mode 0600), the one the studio reads")
      .flag("insecure", "no key: accept datagrams made with the public zero key, loopback only")
      .option("make-key", "KEY", "make a new key file KEY (mode 0600) and exit")
      .option("bind", "ADDR", "numeric IPv4 address to listen on", "127.0.0.1")
      .option("duration", "S", "exit after S seconds (0: until SIGINT/SIGTERM)", "0")
      .option("hold-ms", "MS", "hold the last target after MS without commands", "100")
      .option("stop-ms", "MS", "safe stop after MS without commands", "500")
      .option("rate", "HZ", "rate of the state reports sent back (the control rate)", "30")
      .option("profile", "FILE",
              "the robot's profile (JSON: workspace box, speed limits, largest step, home pose; "
              "docs/devices.md): its box and step are enforced, the model robot starts at its "
              "home and moves at its speeds")
      .option("limits", "L0,..,L5,U0,..,U5",
              "12 comma-separated numbers: the lower bounds of x y z rx ry rz (m, rad), then the "
              "upper ones; a target outside is refused and the robot holds (default -5..5 m, "
              "-6.3..6.3 rad)",
              "");
  return cubedagger::options::run_main(p, argc, argv, [&] { return receive(p); });
}

namespace {

// The options into the robot side's; UsageError for every mistake.
RobotSideOptions robot_side_options(const cubedagger::options::ArgParser& p) {
  using cubedagger::options::UsageError;
  RobotSideOptions o;
  if (!p.has("port")) throw UsageError("missing option --port");
  if (!p.has("log")) throw UsageError("missing option --log");
  o.port = int(p.get_int("port", 0, 65535));
  o.bind = p.get("bind");
  o.insecure = p.flag_set("insecure");
  if (p.has("key-file")) {
    if (o.insecure) throw UsageError("--insecure and --key-file exclude each other: choose one");
    o.key = LinkKey::load(p.get("key-file"));  // runtime_error naming the fix: exit 1
  }
  o.rule.hold_after_ms = p.get_double("hold-ms", 0, 1e9);
  o.rule.stop_after_ms = p.get_double("stop-ms", 0, 1e9);
  if (p.has("profile")) {
    if (p.has("limits"))
      throw UsageError(
          "--profile and --limits exclude each other: the "
          "profile's workspace is the limits");
    RobotProfile::load(p.get("profile")).apply(o.rule);  // runtime_error naming the fix: exit 1
  }
  if (const std::string limits = p.get("limits"); !limits.empty()) {
    if (!parse_limits(limits, o.rule.limits))
      throw UsageError("--limits needs 12 comma-separated numbers, got '" + limits + "'");
    try {
      o.rule.limits.validate();
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  if (!(o.rule.hold_after_ms > 0) || !(o.rule.stop_after_ms > o.rule.hold_after_ms))
    throw UsageError("need 0 < --hold-ms < --stop-ms");
  try {
    check_robot_side_options(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return o;
}

int make_key(const std::string& path) {
  LinkKey::make_file(path);
  std::printf(
      "made the link key %s (32 random bytes, mode 0600): give it to the robot side "
      "(--key-file) and to the studio (--key-file, or Robot key in the session dialog)\n",
      path.c_str());
  return 0;
}

int receive(const cubedagger::options::ArgParser& p) {
  if (p.has("make-key")) return make_key(p.get("make-key"));
  RobotSideOptions o = robot_side_options(p);
  const std::string log_path = p.get("log");
  const double duration_s = p.get_double("duration", 0, 1e9);
  const double rate_hz = p.get_double("rate", 1, 1000);

  FILE* log = log_path == "-" ? stdout : std::fopen(log_path.c_str(), "w");
  if (!log) {
    std::fprintf(stderr, "cannot write the log %s: %s\n", log_path.c_str(), std::strerror(errno));
    return 1;
  }
  std::setvbuf(log, nullptr, _IOLBF, 0);  // whole lines, readable while it runs
  o.log = log;
  RobotSide side(o);  // runtime_error "cannot listen on ...": exit 1

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::fprintf(log,
               "# cubedagger-robot-receiver protocol=%u port=%d hold_ms=%g stop_ms=%g key=%s\n",
               unsigned(kVersion), side.port(), o.rule.hold_after_ms, o.rule.stop_after_ms,
               o.insecure ? "insecure" : "file");
  std::printf("listening on %s:%d\n", o.bind.c_str(), side.port());
  std::fflush(stdout);

  // The model robot: it moves to its target at the profile's speeds (without a profile it is
  // where its target is; before the first one nowhere known), and stays where it was when it
  // stops.
  std::array<double, 6> measured{};
  bool known = false;
  std::array<double, 6> speed{};
  speed.fill(1e9);
  if (p.has("profile")) {
    const RobotProfile profile = RobotProfile::load(p.get("profile"));
    measured = profile.home;
    speed = profile.max_speed;
    known = true;
  }
  std::int64_t last_move = now_ns();
  side.report(measured, last_move, known);  // what the first answer to a sender says
  const auto period_ns = std::int64_t(1e9 / rate_hz);
  const std::int64_t t0 = now_ns();
  std::int64_t next_report = t0;
  while (!g_stop) {
    if (duration_s > 0 && double(now_ns() - t0) * 1e-9 >= duration_s) break;
    const RobotState s = side.pump(2);  // the rule is applied at least every 2 ms
    const std::int64_t t = now_ns();
    const double dt = double(t - last_move) * 1e-9;
    last_move = t;
    if ((s == RobotState::kTracking || s == RobotState::kHolding) && !side.logic().standing()) {
      const auto& target = side.logic().commanded();
      for (std::size_t i = 0; i < 6; ++i) {
        const double d = known ? speed[i] * dt : 1e9;
        measured[i] = std::clamp(target[i], measured[i] - d, measured[i] + d);
      }
      known = true;
    }
    if (t >= next_report) {
      side.report(measured, t, known);
      next_report += period_ns;
      if (next_report < t) next_report = t + period_ns;  // overrun: no burst
    }
  }
  std::fprintf(log, "t_ms=%.3f event=summary %s\n", side.t_ms(now_ns()),
               side.summary_words().c_str());
  if (log != stdout) std::fclose(log);
  std::printf("%s\n", side.summary_sentence().c_str());
  return 0;
}

}  // namespace
