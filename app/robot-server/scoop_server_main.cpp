// cubedagger-scoop-server: the simulated scooping robot behind the robot link, in a process of
// its own, as a real robot would stand behind it. It receives the authenticated target stream
// over UDP through the robot side that cubedagger-robot-receiver uses (hold the last target
// after 100 ms without commands, stop safely after 500 ms: the torso stays where it is; a
// protective stop latches until the operator's release), steps the robot at 30 Hz, reports its
// measured torso pose back at that rate, and streams its onboard camera as MJPEG over HTTP (what
// OpenCV reads from IP cameras), so that the studio teaches it through its real path:
// `cubedagger-studio --task scoop --robot HOST:PORT --robot-key KEY --camera http://HOST:CPORT/`.
//
//   cubedagger-scoop-server --port P (--key-file KEY | --insecure) [--camera-port Q]
//                           [--bind ADDR] [--log FILE] [--seed N] [--duration S] [--hold-ms MS]
//                           [--stop-ms MS]
// (the project's option parser, app/options: --name value or --name=value, --help).
//
// It prints "listening on ADDR:PORT camera http://ADDR:Q/" once ready (port 0: any free port)
// and a summary at the end (after --duration, SIGINT or SIGTERM). The log has the robot side's
// lines (t_ms=... event=state from=... to=... age_ms=... pose=...: the measured torso pose at the
// change) plus one line per episode. A protective stop stops the torso where it is measured; a
// hold keeps the last target (before the first target and after a stop: the torso stays where
// it stands). After a safe stop, the next command starts a new episode: the balls are set out
// again (seed + episode), as an operator would between two episodes while the robot stands.

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "camera_stream.hpp"
#include "cubedagger/devices/robot_loop.hpp"
#include "cubedagger/devices/robot_options.hpp"
#include "cubedagger/devices/robot_side.hpp"
#include "cubedagger/options/options.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "scoop_control.hpp"

using namespace cubedagger;
using namespace cubedagger::devices::link;
using cubedagger::options::ArgParser;
using cubedagger::options::UsageError;

namespace {

struct ServerOptions {
  RobotSideSetup link;
  int camera_port = 0;
  std::string log_path;
  std::uint64_t seed = 0;
  double duration_s = 0;
};

ServerOptions parse_options(const ArgParser& p) {
  ServerOptions o;
  LinkArguments a;
  a.port = int(p.get_int("port", 0, 65535));
  o.camera_port = int(p.get_int("camera-port", 0, 65535));
  o.log_path = p.get("log");
  a.bind = p.get("bind");
  o.seed = static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62));
  o.duration_s = p.get_double("duration", 0, 1e9);
  a.hold_ms = p.get_double("hold-ms", 0, 1e9);
  a.stop_ms = p.get_double("stop-ms", 0, 1e9);
  if (p.has("profile")) a.profile = p.get("profile");
  if (p.has("limits")) a.limits = p.get("limits");
  a.insecure = p.flag_set("insecure");
  if (p.has("key-file")) a.key_file = p.get("key-file");
  try {
    o.link = robot_side_setup(a);  // runtime_error for a key or profile naming the fix: exit 1
  } catch (const LinkUsageError& e) {
    throw UsageError(e.what());
  }
  return o;
}

// The robot moves no faster than the profile allows (its setpoint's rate limit).
scoop::ScoopConfig robot_config(const std::optional<RobotProfile>& profile) {
  scoop::ScoopConfig config;
  config.episode_steps = 1 << 30;  // the studio ends its episodes; the robot just runs
  if (profile) {
    const auto& v = profile->max_speed;
    config.max_linear_speed_m_s = std::min({config.max_linear_speed_m_s, v[0], v[1], v[2]});
    config.max_angular_speed_rad_s = std::min({config.max_angular_speed_rad_s, v[3], v[4], v[5]});
  }
  return config;
}

// A robot's control thread runs at real-time priority where it may, so that the hold and stop
// rule fires on time on a busy machine; without the permission it runs as it is.
bool try_realtime() {
  sched_param sp{};
  sp.sched_priority = 30;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

// The log's summary line and standard output's sentence, at the end.
void write_summary(const RobotSide& side, const robot_server::ScoopControl& control,
                   const robot_server::CameraStream& stream, const scoop::ScoopRobot& robot) {
  char words[256];
  std::snprintf(words, sizeof words, " episodes=%lld steps=%lld frames_streamed=%lld pose=%s",
                static_cast<long long>(control.episodes()), static_cast<long long>(control.steps()),
                static_cast<long long>(stream.frames_sent()),
                robot_server::pose_text(robot).c_str());
  side.log_summary(words);
  std::printf("%s; %lld steps; %lld camera frames streamed\n", side.summary_sentence().c_str(),
              static_cast<long long>(control.steps()),
              static_cast<long long>(stream.frames_sent()));
}

// The targets come over the link (RobotSide, ScoopControl: UDP in, the measured pose back), the
// camera goes out on its own port (CameraStream: MJPEG over HTTP); one loop steps the robot.
int serve(const ArgParser& p) {
  const ServerOptions o = parse_options(p);
  const RobotLog log(o.log_path);
  RobotSideOptions side_options = o.link.side;
  side_options.log = log.file();
  RobotSide side(side_options);
  scoop::ScoopRobot robot(robot_config(o.link.profile));
  robot_server::CameraStream stream(robot, side_options.bind, o.camera_port);
  const auto& stop = stop_on_signals();
  const bool realtime = try_realtime();
  side.log_header("cubedagger-scoop-server", " realtime=" + std::to_string(realtime ? 1 : 0));
  robot_server::ScoopControl control(robot, side, log.file(), o.seed);
  const std::string& bind = side_options.bind;
  std::printf("listening on %s:%d camera http://%s:%d/\n", bind.c_str(), side.port(), bind.c_str(),
              stream.port());
  std::fflush(stdout);

  RobotLoop loop(side, 30);  // datagrams as they come, the robot stepped at 30 Hz
  loop.control_step = [&](std::int64_t) { control.step(); };
  loop.run(o.duration_s, stop);
  write_summary(side, control, stream, robot);
  stream.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ArgParser p(
      "cubedagger-scoop-server",
      "The simulated scooping robot behind the robot link, in a process of its own: receives\n"
      "the authenticated target stream over UDP, holds the last target after --hold-ms without\n"
      "commands and stops safely after --stop-ms, latches a protective stop until the\n"
      "operator's release, steps the robot at 30 Hz and reports its measured pose back, and\n"
      "streams its onboard camera as MJPEG over HTTP. Prints \"listening on ADDR:PORT camera\n"
      "http://ADDR:Q/\" once ready and a summary at the end (after --duration, SIGINT or\n"
      "SIGTERM).");
  p.option("port", "P", "UDP port of the robot link (0: any free port, printed)", "", true)
      .option("key-file", "KEY",
              "the link key (32 bytes, mode 0600; make one with cubedagger-robot-receiver "
              "--make-key KEY), the one the studio reads")
      .flag("insecure", "no key: accept datagrams made with the public zero key, loopback only")
      .option("camera-port", "Q", "TCP port of the MJPEG camera stream (0: any free port)", "0")
      .option("bind", "ADDR", "numeric IPv4 address to listen on", "127.0.0.1")
      .option("log", "FILE", "the robot side's log ('-': standard output; default none)", "")
      .option("seed", "N", "seed of the first episode's ball placement", "0")
      .option("duration", "S", "exit after S seconds (0: until SIGINT/SIGTERM)", "0")
      .option("hold-ms", "MS", "hold the last target after MS without commands", "100")
      .option("stop-ms", "MS", "stop safely after MS without commands", "500")
      .option("profile", "FILE",
              "the robot's profile (JSON: workspace box, speed limits, largest step, home pose; "
              "docs/devices.md): targets outside its box or too far a step are refused, the "
              "torso moves no faster than its speeds")
      .option("limits", "L0,..,L5,U0,..,U5",
              "12 comma-separated numbers: the lower bounds of x y z rx ry rz (m, rad), then the "
              "upper ones; a target outside is refused and the robot holds");
  return cubedagger::options::run_main(p, argc, argv, [&] { return serve(p); });
}
