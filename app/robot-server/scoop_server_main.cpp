// cubedagger-scoop-server: the simulated scooping robot behind the robot link, in a process of
// its own, as a real robot would stand behind it. It receives the target stream over UDP, applies
// the link's rule (hold the last target after 100 ms without commands, stop safely after 500 ms:
// the torso stays where it is), steps the robot at 30 Hz, and streams its onboard camera as
// MJPEG over HTTP (what OpenCV reads from IP cameras), so that the studio teaches it through its
// real path: `cubedagger-studio --task scoop --robot HOST:PORT --camera http://HOST:CPORT/`.
//
//   cubedagger-scoop-server --port P [--camera-port Q] [--bind ADDR] [--log FILE] [--seed N]
//                           [--duration S] [--hold-ms MS] [--stop-ms MS]
// (the project's option parser, devices/options: --name value or --name=value, --help).
//
// It prints "listening on ADDR:PORT camera http://ADDR:Q/" once ready (port 0: any free port)
// and a summary at the end (after --duration, SIGINT or SIGTERM). The log has the receiver's
// lines (t_ms=... event=state from=... to=... age_ms=... pose=...: the measured torso pose at the
// change) plus one line per episode. A protective-stop datagram stops the torso where it is
// measured; a hold datagram keeps the last target (before the first target and after a stop:
// the torso stays where it stands). After a safe stop, the next command starts a new episode:
// the balls are set out again (seed + episode), as an operator would between two episodes while
// the robot stands.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "cubedagger/devices/robot_link.hpp"
#include "cubedagger/options.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"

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

int listen_socket(int type, const std::string& addr_text, int port, int& bound_port,
                  std::string& error) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, addr_text.c_str(), &addr.sin_addr) != 1) {
    error = "--bind needs a numeric IPv4 address, got '" + addr_text + "'";
    return -1;
  }
  const int fd = ::socket(AF_INET, type | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  const int one = 1;
  if (fd >= 0 && type == SOCK_STREAM) ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      (type == SOCK_STREAM && ::listen(fd, 4) != 0)) {
    error = "cannot listen on " + addr_text + ":" + std::to_string(port) + ": " +
            std::strerror(errno) + ": choose another port or --bind";
    if (fd >= 0) ::close(fd);
    return -1;
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  bound_port = ntohs(addr.sin_port);
  return fd;
}

bool send_all(int fd, const void* data, std::size_t size) {
  const auto* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::send(fd, p, size, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= std::size_t(n);
  }
  return true;
}

// The camera as an MJPEG stream: one thread accepts viewers, one thread per viewer sends each
// new frame as a JPEG part of a multipart/x-mixed-replace response.
class MjpegServer {
 public:
  MjpegServer(int fd, const scoop::SimCamera& camera) : fd_(fd), camera_(camera) {
    accept_thread_ = std::thread([this] { accept_loop(); });
  }
  ~MjpegServer() {
    quit_.store(true);
    if (accept_thread_.joinable()) accept_thread_.join();
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& t : viewers_)
      if (t.joinable()) t.join();
    ::close(fd_);
  }
  std::int64_t frames_sent() const { return sent_.load(); }

 private:
  void accept_loop() {
    while (!quit_.load()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const int client = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (client < 0) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      viewers_.emplace_back([this, client] { serve(client); });
    }
  }
  void serve(int client) {
    // Read (and ignore) the request head; any path gets the stream.
    char buf[2048];
    pollfd p{client, POLLIN, 0};
    if (::poll(&p, 1, 2000) > 0) (void)!::recv(client, buf, sizeof buf, 0);
    const char head[] =
        "HTTP/1.0 200 OK\r\nCache-Control: no-cache\r\nConnection: close\r\n"
        "Content-Type: multipart/x-mixed-replace;boundary=cubedaggerframe\r\n\r\n";
    bool ok = send_all(client, head, sizeof head - 1);
    devices::Frame frame;
    std::vector<unsigned char> jpeg;
    while (ok && !quit_.load()) {
      if (!camera_.wait_frame(frame.index + 1, frame, 100)) continue;
      cv::imencode(".jpg", frame.image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85});
      char part[160];
      const int n = std::snprintf(part, sizeof part,
                                  "--cubedaggerframe\r\nContent-Type: image/jpeg\r\n"
                                  "Content-Length: %zu\r\n\r\n",
                                  jpeg.size());
      ok = send_all(client, part, std::size_t(n)) && send_all(client, jpeg.data(), jpeg.size()) &&
           send_all(client, "\r\n", 2);
      if (ok) ++sent_;
    }
    ::close(client);
  }

  int fd_;
  const scoop::SimCamera& camera_;
  std::atomic<bool> quit_{false};
  std::atomic<std::int64_t> sent_{0};
  std::mutex mutex_;
  std::vector<std::thread> viewers_;  // guarded by mutex_
  std::thread accept_thread_;
};

// The measured torso pose, "x,y,z,rx,ry,rz" (m, rad), as the log reports it.
std::string pose_text(const scoop::ScoopRobot& robot) {
  const Vec p = robot.torso_pose();
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", p[0], p[1], p[2], p[3], p[4],
                p[5]);
  return buf;
}

int serve(const cubedagger::options::ArgParser& p);

}  // namespace

int main(int argc, char** argv) {
  cubedagger::options::ArgParser p(
      "cubedagger-scoop-server",
      "The simulated scooping robot behind the robot link, in a process of its own: receives\n"
      "the target stream over UDP, holds the last target after --hold-ms without commands and\n"
      "stops safely after --stop-ms, steps the robot at 30 Hz, and streams its onboard camera\n"
      "as MJPEG over HTTP. Prints \"listening on ADDR:PORT camera http://ADDR:Q/\" once ready\n"
      "and a summary at the end (after --duration, SIGINT or SIGTERM).");
  p.option("port", "P", "UDP port of the robot link (0: any free port, printed)", "", true)
      .option("camera-port", "Q", "TCP port of the MJPEG camera stream (0: any free port)", "0")
      .option("bind", "ADDR", "numeric IPv4 address to listen on", "127.0.0.1")
      .option("log", "FILE", "the receiver's log ('-': standard output; default none)", "")
      .option("seed", "N", "seed of the first episode's ball placement", "0")
      .option("duration", "S", "exit after S seconds (0: until SIGINT/SIGTERM)", "0")
      .option("hold-ms", "MS", "hold the last target after MS without commands", "100")
      .option("stop-ms", "MS", "stop safely after MS without commands", "500");
  return cubedagger::options::run_main(p, argc, argv, [&] { return serve(p); });
}

namespace {

int serve(const cubedagger::options::ArgParser& p) {
  using cubedagger::options::UsageError;
  const int port = int(p.get_int("port", 0, 65535));
  const int camera_port = int(p.get_int("camera-port", 0, 65535));
  const std::string log_path = p.get("log"), bind_addr = p.get("bind");
  const auto seed = static_cast<std::uint64_t>(p.get_int("seed", 0, 1LL << 62));
  const double duration_s = p.get_double("duration", 0, 1e9);
  ReceiverLogic::Rule rule;
  rule.hold_after_ms = p.get_double("hold-ms", 0, 1e9);
  rule.stop_after_ms = p.get_double("stop-ms", 0, 1e9);
  if (!(rule.hold_after_ms > 0) || !(rule.stop_after_ms > rule.hold_after_ms))
    throw UsageError("need 0 < --hold-ms < --stop-ms");

  FILE* log = nullptr;
  if (log_path == "-") {
    log = stdout;
  } else if (!log_path.empty()) {
    log = std::fopen(log_path.c_str(), "w");
    if (!log) {
      std::fprintf(stderr, "cannot write the log %s: %s\n", log_path.c_str(), std::strerror(errno));
      return 1;
    }
    std::setvbuf(log, nullptr, _IOLBF, 0);
  }

  std::string error;
  int udp_port = 0, http_port = 0;
  const int udp = listen_socket(SOCK_DGRAM, bind_addr, port, udp_port, error);
  if (udp < 0) {
    std::fprintf(stderr, "cubedagger-scoop-server: %s\n", error.c_str());
    return 1;
  }
  const int http = listen_socket(SOCK_STREAM, bind_addr, camera_port, http_port, error);
  if (http < 0) {
    std::fprintf(stderr, "cubedagger-scoop-server: %s\n", error.c_str());
    return 1;
  }

  std::unique_ptr<scoop::ScoopRobot> robot;
  try {
    scoop::ScoopConfig config;
    config.episode_steps = 1 << 30;  // the studio ends its episodes; the robot just runs
    robot = std::make_unique<scoop::ScoopRobot>(config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cubedagger-scoop-server: %s\n", e.what());
    return 1;
  }
  scoop::SimCamera camera(*robot);
  camera.start();
  MjpegServer stream(http, camera);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  // A robot's control thread runs at real-time priority where it may, so that the hold and stop
  // rule fires on time on a busy machine; without the permission it runs as it is.
  sched_param sp{};
  sp.sched_priority = 30;
  const bool realtime = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;

  ReceiverLogic logic(rule);
  const std::int64_t t0 = now_ns();
  auto t_ms = [&](std::int64_t t) { return double(t - t0) * 1e-6; };
  if (log)
    std::fprintf(
        log, "# cubedagger-scoop-server protocol=%u port=%d hold_ms=%g stop_ms=%g realtime=%d\n",
        unsigned(kVersion), udp_port, rule.hold_after_ms, rule.stop_after_ms, realtime ? 1 : 0);

  std::int64_t episode = 0, steps = 0, episode_steps = 0;
  VecF obs;
  robot->reset(seed, obs);
  Vec action = Vec::Zero(scoop::kPoseDim), hold = robot->to_normalised(robot->torso_pose());
  RobotState state = logic.state();
  bool stopped_since_episode = false;
  // Standing where it is: before the first target and after a stop, a hold (a hold datagram or a
  // silence under 500 ms) keeps the torso where it stands; there is no last target to hold (or
  // only one from before the stop, which the robot no longer tracks).
  bool standing = true;
  std::printf("listening on %s:%d camera http://%s:%d/\n", bind_addr.c_str(), udp_port,
              bind_addr.c_str(), http_port);
  std::fflush(stdout);

  const std::int64_t period_ns = 1'000'000'000LL / 30;
  std::int64_t next = now_ns();
  std::uint8_t buf[2048];
  while (!g_stop) {
    if (duration_s > 0 && double(now_ns() - t0) * 1e-9 >= duration_s) break;
    // Take every datagram that arrived, applying the rule at least every 2 ms until the tick.
    for (;;) {
      const std::int64_t now = now_ns();
      for (;;) {
        const ssize_t n = ::recv(udp, buf, sizeof buf, MSG_DONTWAIT);
        if (n < 0) break;
        TargetPacket pkt;
        std::int64_t skipped = 0;
        DecodeError err = DecodeError::kOk;
        if (logic.on_datagram(buf, std::size_t(n), now_ns(), pkt, skipped, err) ==
                ReceiverLogic::Verdict::kBad &&
            log)
          std::fprintf(log, "t_ms=%.3f event=bad reason=%s bytes=%zd\n", t_ms(now_ns()),
                       to_string(err), n);
      }
      const RobotState before = state;
      state = logic.update(now_ns());
      if (state != before) {
        if (log)
          std::fprintf(log, "t_ms=%.3f event=state from=%s to=%s age_ms=%.3f pose=%s\n",
                       t_ms(now_ns()), to_string(before), to_string(state), logic.age_ms(now_ns()),
                       pose_text(*robot).c_str());
        if (state == RobotState::kStopped || state == RobotState::kProtectiveStop) {
          // A safe stop holds the torso where it is now.
          hold = robot->to_normalised(robot->torso_pose());
          stopped_since_episode = true;
          standing = true;
        }
        if (state == RobotState::kTracking && stopped_since_episode && episode_steps > 0) {
          // Commands again after a stop: the next episode, with the balls set out anew.
          if (log)
            std::fprintf(log, "t_ms=%.3f event=episode index=%lld steps=%lld score=%d\n",
                         t_ms(now_ns()), static_cast<long long>(episode),
                         static_cast<long long>(episode_steps), robot->score());
          ++episode;
          robot->reset(seed + std::uint64_t(episode), obs);
          episode_steps = 0;
          stopped_since_episode = false;
        }
        if (state == RobotState::kTracking) standing = false;
      }
      if (now >= next) break;
      pollfd p{udp, POLLIN, 0};
      ::poll(&p, 1, int(std::min<std::int64_t>(2, (next - now) / 1'000'000 + 1)));
    }
    next += period_ns;
    if (next < now_ns()) next = now_ns() + period_ns;  // overrun: no burst

    // The 30 Hz step: track the newest target, or hold the last one, or stand where stopped.
    const auto& target = logic.commanded();
    switch (standing && state == RobotState::kHolding ? RobotState::kWaiting : state) {
      case RobotState::kTracking:
      case RobotState::kHolding: {
        Vec physical(scoop::kPoseDim);
        for (int i = 0; i < scoop::kPoseDim; ++i) physical[i] = target[std::size_t(i)];
        action = robot->to_normalised(physical);
        break;
      }
      case RobotState::kWaiting:
      case RobotState::kStopped:
      case RobotState::kProtectiveStop:
        action = hold;
        break;
    }
    try {
      robot->step(action.cwiseMax(-1.0).cwiseMin(1.0), obs);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cubedagger-scoop-server: %s; the scene starts over\n", e.what());
      robot->reset(seed + std::uint64_t(++episode), obs);
    }
    ++steps;
    if (state == RobotState::kTracking) ++episode_steps;
  }
  const auto& c = logic.counters();
  if (log) {
    std::fprintf(log,
                 "t_ms=%.3f event=summary datagrams=%lld accepted=%lld missing=%lld late=%lld "
                 "duplicates=%lld bad=%lld holds=%lld stops=%lld episodes=%lld steps=%lld "
                 "frames_streamed=%lld state=%s pose=%s\n",
                 t_ms(now_ns()), static_cast<long long>(c.datagrams),
                 static_cast<long long>(c.accepted), static_cast<long long>(c.missing),
                 static_cast<long long>(c.late), static_cast<long long>(c.duplicates),
                 static_cast<long long>(c.bad), static_cast<long long>(c.holds),
                 static_cast<long long>(c.stops), static_cast<long long>(episode + 1),
                 static_cast<long long>(steps), static_cast<long long>(stream.frames_sent()),
                 to_string(logic.state()), pose_text(*robot).c_str());
    if (log != stdout) std::fclose(log);
  }
  std::printf(
      "received %lld datagrams (%lld accepted, %lld missing, %lld bad); %lld holds, %lld stops; "
      "%lld steps; %lld camera frames streamed\n",
      static_cast<long long>(c.datagrams), static_cast<long long>(c.accepted),
      static_cast<long long>(c.missing), static_cast<long long>(c.bad),
      static_cast<long long>(c.holds), static_cast<long long>(c.stops),
      static_cast<long long>(steps), static_cast<long long>(stream.frames_sent()));
  camera.stop();
  ::close(udp);
  return 0;
}

}  // namespace
