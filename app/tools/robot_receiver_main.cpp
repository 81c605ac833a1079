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
#include <cstdio>
#include <optional>
#include <string>

#include "cubedagger/devices/robot_loop.hpp"
#include "cubedagger/devices/robot_options.hpp"
#include "cubedagger/devices/robot_side.hpp"
#include "cubedagger/options/options.hpp"

using namespace cubedagger::devices::link;
using cubedagger::options::ArgParser;
using cubedagger::options::UsageError;

namespace {

int receive(const ArgParser& p);

}  // namespace

int main(int argc, char** argv) {
  ArgParser p(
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

// The link options from the command line; UsageError for every mistake.
RobotSideSetup link_setup(const ArgParser& p) {
  if (!p.has("port")) throw UsageError("missing option --port");
  if (!p.has("log")) throw UsageError("missing option --log");
  LinkArguments a;
  a.port = int(p.get_int("port", 0, 65535));
  a.bind = p.get("bind");
  a.insecure = p.flag_set("insecure");
  if (p.has("key-file")) a.key_file = p.get("key-file");
  a.hold_ms = p.get_double("hold-ms", 0, 1e9);
  a.stop_ms = p.get_double("stop-ms", 0, 1e9);
  if (p.has("profile")) a.profile = p.get("profile");
  if (p.has("limits")) a.limits = p.get("limits");
  try {
    return robot_side_setup(a);  // runtime_error for a key or profile naming the fix: exit 1
  } catch (const LinkUsageError& e) {
    throw UsageError(e.what());
  }
}

// The model robot: it moves to its target at the profile's speeds (without a profile it is where
// its target is; before the first one nowhere known), and stays where it was when it stops.
class ModelRobot {
 public:
  ModelRobot(RobotSide& side, const std::optional<RobotProfile>& profile) : side_(side) {
    speed_.fill(1e9);
    if (profile) {
      measured_ = profile->home;
      speed_ = profile->max_speed;
      known_ = true;
    }
    last_move_ = side_.now_ns();
  }

  // After every pump: towards the target while tracking or holding one.
  void move(RobotState s, std::int64_t t) {
    const double dt = double(t - last_move_) * 1e-9;
    last_move_ = t;
    if ((s != RobotState::kTracking && s != RobotState::kHolding) || side_.logic().standing())
      return;
    const auto& target = side_.logic().commanded();
    for (std::size_t i = 0; i < 6; ++i) {
      const double d = known_ ? speed_[i] * dt : 1e9;
      measured_[i] = std::clamp(target[i], measured_[i] - d, measured_[i] + d);
    }
    known_ = true;
  }

  // The measured pose to the sender (before the first target, if known, as the first answer).
  void report(std::int64_t t) { side_.report(measured_, t, known_); }

 private:
  RobotSide& side_;
  std::array<double, 6> measured_{};
  std::array<double, 6> speed_{};
  bool known_ = false;
  std::int64_t last_move_ = 0;
};

int make_key(const std::string& path) {
  LinkKey::make_file(path);
  std::printf(
      "made the link key %s (32 random bytes, mode 0600): give it to the robot side "
      "(--key-file) and to the studio (--key-file, or Robot key in the session dialog)\n",
      path.c_str());
  return 0;
}

int receive(const ArgParser& p) {
  if (p.has("make-key")) return make_key(p.get("make-key"));
  RobotSideSetup setup = link_setup(p);
  const double duration_s = p.get_double("duration", 0, 1e9);
  const double rate_hz = p.get_double("rate", 1, 1000);
  const RobotLog log(p.get("log"));
  setup.side.log = log.file();
  RobotSide side(setup.side);  // runtime_error "cannot listen on ...": exit 1
  const auto& stop = stop_on_signals();
  side.log_header("cubedagger-robot-receiver");
  std::printf("listening on %s:%d\n", setup.side.bind.c_str(), side.port());
  std::fflush(stdout);

  ModelRobot robot(side, setup.profile);
  robot.report(side.now_ns());  // what the first answer to a sender says
  RobotLoop loop(side, rate_hz);
  loop.after_pump = [&](RobotState s, std::int64_t t) { robot.move(s, t); };
  loop.control_step = [&](std::int64_t t) { robot.report(t); };
  loop.run(duration_s, stop);
  side.log_summary();
  std::printf("%s\n", side.summary_sentence().c_str());
  return 0;
}

}  // namespace
