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
// (the project's option parser, devices/options: --name value or --name=value, --help).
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
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cubedagger/devices/robot_profile.hpp"
#include "cubedagger/devices/robot_side.hpp"
#include "cubedagger/options/options.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "mjpeg_server.hpp"

using namespace cubedagger;
using namespace cubedagger::devices::link;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

struct ServerOptions {
  RobotSideOptions side;
  std::optional<RobotProfile> profile;
  int camera_port = 0;
  std::string log_path;
  std::uint64_t seed = 0;
  double duration_s = 0;
};

// "L0,..,L5,U0,..,U5": the lower bounds of x y z rx ry rz, then the upper ones.
TargetLimits parse_limits(const std::string& text) {
  using cubedagger::options::UsageError;
  TargetLimits limits;
  std::vector<double> v;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    double x = 0;
    if (!cubedagger::options::parse_double(text.substr(start, comma - start), x)) break;
    v.push_back(x);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (v.size() != 12)
    throw UsageError("--limits needs 12 comma-separated numbers, got '" + text + "'");
  for (std::size_t i = 0; i < 6; ++i) {
    limits.lower[i] = v[i];
    limits.upper[i] = v[i + 6];
  }
  try {
    limits.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return limits;
}

ServerOptions parse_options(const cubedagger::options::ArgParser& p) {
  using cubedagger::options::UsageError;
  ServerOptions o;
  o.side.port = int(p.get_int("port", 0, 65535));
  o.camera_port = int(p.get_int("camera-port", 0, 65535));
  o.log_path = p.get("log");
  o.side.bind = p.get("bind");
  o.seed = static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62));
  o.duration_s = p.get_double("duration", 0, 1e9);
  o.side.rule.hold_after_ms = p.get_double("hold-ms", 0, 1e9);
  o.side.rule.stop_after_ms = p.get_double("stop-ms", 0, 1e9);
  if (!(o.side.rule.hold_after_ms > 0) || !(o.side.rule.stop_after_ms > o.side.rule.hold_after_ms))
    throw UsageError("need 0 < --hold-ms < --stop-ms");
  if (p.has("profile")) {
    if (p.has("limits"))
      throw UsageError(
          "--profile and --limits exclude each other: the profile's workspace is "
          "the limits");
    o.profile = RobotProfile::load(p.get("profile"));  // runtime_error naming the fix: exit 1
    o.profile->apply(o.side.rule);
  }
  if (p.has("limits")) o.side.rule.limits = parse_limits(p.get("limits"));
  o.side.insecure = p.flag_set("insecure");
  if (p.has("key-file")) {
    if (o.side.insecure) throw UsageError("--insecure and --key-file exclude each other");
    o.side.key = LinkKey::load(p.get("key-file"));
  }
  try {
    check_robot_side_options(o.side);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return o;
}

FILE* open_log(const std::string& path) {
  if (path.empty()) return nullptr;
  if (path == "-") return stdout;
  FILE* log = std::fopen(path.c_str(), "w");
  if (!log) throw std::runtime_error("cannot write the log " + path + ": " + std::strerror(errno));
  std::setvbuf(log, nullptr, _IOLBF, 0);
  return log;
}

// The measured torso pose, "x,y,z,rx,ry,rz" (m, rad), as the log reports it.
std::string pose_text(const scoop::ScoopRobot& robot) {
  const Vec p = robot.torso_pose();
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", p[0], p[1], p[2], p[3], p[4],
                p[5]);
  return buf;
}

std::array<double, 6> pose_array(const Vec& v) {
  std::array<double, 6> a{};
  for (int i = 0; i < 6; ++i) a[std::size_t(i)] = v[i];
  return a;
}

// What the robot does with the link's state, one 30 Hz step at a time.
class ScoopControl {
 public:
  ScoopControl(scoop::ScoopRobot& robot, RobotSide& side, FILE* log, std::uint64_t seed)
      : robot_(robot), side_(side), log_(log), seed_(seed) {
    robot_.reset(seed_, obs_);
    hold_ = robot_.to_normalised(robot_.torso_pose());
    side_.state_note = [this] { return " pose=" + pose_text(robot_); };
    side_.on_state = [this](RobotState from, RobotState to, std::int64_t t) {
      on_state(from, to, t);
    };
  }

  // One control step: track the newest target, hold the last one, or stand where stopped; then
  // report the measured pose.
  void step() {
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
    side_.report(pose_array(robot_.torso_pose()), now_ns());
  }

  std::int64_t steps() const { return steps_; }
  std::int64_t episodes() const { return episode_ + 1; }

 private:
  void on_state(RobotState, RobotState to, std::int64_t t) {
    if (to == RobotState::kStopped || to == RobotState::kProtectiveStop) {
      // A safe stop holds the torso where it is now.
      hold_ = robot_.to_normalised(robot_.torso_pose());
      stopped_since_episode_ = true;
    }
    if (to == RobotState::kTracking && stopped_since_episode_ && episode_steps_ > 0) {
      // Commands again after a stop: the next episode, with the balls set out anew.
      if (log_)
        std::fprintf(log_, "t_ms=%.3f event=episode index=%lld steps=%lld score=%d\n",
                     side_.t_ms(t), static_cast<long long>(episode_),
                     static_cast<long long>(episode_steps_), robot_.score());
      ++episode_;
      robot_.reset(seed_ + std::uint64_t(episode_), obs_);
      hold_ = robot_.to_normalised(robot_.torso_pose());
      episode_steps_ = 0;
      stopped_since_episode_ = false;
    }
  }

  scoop::ScoopRobot& robot_;
  RobotSide& side_;
  FILE* log_;
  std::uint64_t seed_;
  VecF obs_;
  Vec hold_;
  std::int64_t episode_ = 0, steps_ = 0, episode_steps_ = 0;
  bool stopped_since_episode_ = false;
};

// Takes every datagram as it comes (the rule at least every 2 ms) and steps the robot at 30 Hz.
void run(RobotSide& side, ScoopControl& control, double duration_s) {
  const std::int64_t period_ns = 1'000'000'000LL / 30;
  const std::int64_t t0 = now_ns();
  std::int64_t next = t0;
  while (!g_stop) {
    if (duration_s > 0 && double(now_ns() - t0) * 1e-9 >= duration_s) break;
    for (;;) {
      const std::int64_t now = now_ns();
      if (now >= next) break;
      side.pump(int(std::min<std::int64_t>(2, (next - now) / 1'000'000 + 1)));
    }
    side.pump(0);
    next += period_ns;
    if (next < now_ns()) next = now_ns() + period_ns;  // overrun: no burst
    control.step();
  }
}

// A robot's control thread runs at real-time priority where it may, so that the hold and stop
// rule fires on time on a busy machine; without the permission it runs as it is.
bool try_realtime() {
  sched_param sp{};
  sp.sched_priority = 30;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

int serve(const cubedagger::options::ArgParser& p) {
  ServerOptions o = parse_options(p);
  FILE* log = open_log(o.log_path);
  o.side.log = log;
  RobotSide side(o.side);
  std::string error;
  int http_port = 0;
  const int http = robot_server::listen_tcp(o.side.bind, o.camera_port, http_port, error);
  if (http < 0) throw std::runtime_error(error);
  scoop::ScoopConfig config;
  config.episode_steps = 1 << 30;  // the studio ends its episodes; the robot just runs
  if (o.profile) {
    // The robot moves no faster than the profile allows (its setpoint's rate limit).
    const auto& v = o.profile->max_speed;
    config.max_linear_speed_m_s = std::min({config.max_linear_speed_m_s, v[0], v[1], v[2]});
    config.max_angular_speed_rad_s = std::min({config.max_angular_speed_rad_s, v[3], v[4], v[5]});
  }
  scoop::ScoopRobot robot(config);
  scoop::SimCamera camera(robot);
  camera.start();
  robot_server::MjpegServer stream(http, camera);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const bool realtime = try_realtime();
  if (log)
    std::fprintf(log,
                 "# cubedagger-scoop-server protocol=%u port=%d hold_ms=%g stop_ms=%g realtime=%d "
                 "key=%s\n",
                 unsigned(kVersion), side.port(), o.side.rule.hold_after_ms,
                 o.side.rule.stop_after_ms, realtime ? 1 : 0,
                 o.side.insecure ? "insecure" : "file");
  ScoopControl control(robot, side, log, o.seed);
  std::printf("listening on %s:%d camera http://%s:%d/\n", o.side.bind.c_str(), side.port(),
              o.side.bind.c_str(), http_port);
  std::fflush(stdout);
  run(side, control, o.duration_s);
  if (log) {
    std::fprintf(log,
                 "t_ms=%.3f event=summary %s episodes=%lld steps=%lld frames_streamed=%lld "
                 "pose=%s\n",
                 side.t_ms(now_ns()), side.summary_words().c_str(),
                 static_cast<long long>(control.episodes()),
                 static_cast<long long>(control.steps()),
                 static_cast<long long>(stream.frames_sent()), pose_text(robot).c_str());
    if (log != stdout) std::fclose(log);
  }
  std::printf("%s; %lld steps; %lld camera frames streamed\n", side.summary_sentence().c_str(),
              static_cast<long long>(control.steps()),
              static_cast<long long>(stream.frames_sent()));
  camera.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cubedagger::options::ArgParser p(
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
