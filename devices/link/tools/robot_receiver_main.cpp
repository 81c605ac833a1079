// cubedagger-robot-receiver: the reference robot side of the robot link. It receives the target
// stream, logs every datagram, detects gaps, reordering and duplicates, and applies the rule
// "hold the last target after 100 ms without commands, safe stop after 500 ms".
//
//   cubedagger-robot-receiver --port P --log FILE [--bind ADDR] [--duration S]
//                             [--hold-ms MS] [--stop-ms MS] [--limits L0,..,L5,U0,..,U5]
//
// It prints "listening on ADDR:PORT" once bound (with --port 0 the kernel picks the port) and a
// summary line at the end (after --duration seconds, SIGINT or SIGTERM). Log lines are
// "t_ms=<receiver time since start> event=<kind> key=value ...".

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <array>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "cubedagger/devices/robot_link.hpp"
#include "cubedagger/options.hpp"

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
      "The reference robot side of the robot link: receives the target stream, logs every\n"
      "datagram, detects gaps, reordering and duplicates, and holds the last target after\n"
      "--hold-ms without commands, then stops safely after --stop-ms. Prints \"listening on\n"
      "ADDR:PORT\" once bound and a summary line at the end (after --duration, SIGINT or\n"
      "SIGTERM).");
  p.option("port", "P", "UDP port to listen on (0: any free port, printed at start)", "", true)
      .option("log", "FILE", "where to write the log ('-' for standard output)", "", true)
      .option("bind", "ADDR", "numeric IPv4 address to listen on", "127.0.0.1")
      .option("duration", "S", "exit after S seconds (0: until SIGINT/SIGTERM)", "0")
      .option("hold-ms", "MS", "hold the last target after MS without commands", "100")
      .option("stop-ms", "MS", "safe stop after MS without commands", "500")
      .option("limits", "L0,..,L5,U0,..,U5",
              "12 comma-separated numbers: the lower bounds of x y z rx ry rz (m, rad), then the "
              "upper ones; a target outside is refused and the robot holds (default -5..5 m, "
              "-6.3..6.3 rad)",
              "");
  return cubedagger::options::run_main(p, argc, argv, [&] { return receive(p); });
}

namespace {

int receive(const cubedagger::options::ArgParser& p) {
  using cubedagger::options::UsageError;
  const auto port = int(p.get_int("port", 0, 65535));
  const std::string log_path = p.get("log"), bind_addr = p.get("bind");
  const double duration_s = p.get_double("duration", 0, 1e9);
  ReceiverLogic::Rule rule;
  rule.hold_after_ms = p.get_double("hold-ms", 0, 1e9);
  rule.stop_after_ms = p.get_double("stop-ms", 0, 1e9);
  if (const std::string limits = p.get("limits"); !limits.empty()) {
    if (!parse_limits(limits, rule.limits))
      throw UsageError("--limits needs 12 comma-separated numbers, got '" + limits + "'");
    try {
      rule.limits.validate();
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  if (!(rule.hold_after_ms > 0) || !(rule.stop_after_ms > rule.hold_after_ms))
    throw UsageError("need 0 < --hold-ms < --stop-ms");

  FILE* log = log_path == "-" ? stdout : std::fopen(log_path.c_str(), "w");
  if (!log) {
    std::fprintf(stderr, "cannot write the log %s: %s\n", log_path.c_str(), std::strerror(errno));
    return 1;
  }
  std::setvbuf(log, nullptr, _IOLBF, 0);  // whole lines, readable while it runs

  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, bind_addr.c_str(), &addr.sin_addr) != 1)
    throw UsageError("--bind needs a numeric IPv4 address, got '" + bind_addr + "'");
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    std::fprintf(stderr, "cannot listen on %s:%d: %s: choose another --port or --bind\n",
                 bind_addr.c_str(), static_cast<int>(port), std::strerror(errno));
    return 1;
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const int bound_port = ntohs(addr.sin_port);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  ReceiverLogic logic(rule);
  const std::int64_t t0 = now_ns();
  auto t_ms = [&](std::int64_t t) { return (t - t0) * 1e-6; };
  std::fprintf(log, "# cubedagger-robot-receiver protocol=%u port=%d hold_ms=%g stop_ms=%g\n",
               static_cast<unsigned>(kVersion), bound_port, rule.hold_after_ms, rule.stop_after_ms);
  std::printf("listening on %s:%d\n", bind_addr.c_str(), bound_port);
  std::fflush(stdout);

  RobotState state = logic.state();
  auto log_state = [&](std::int64_t t) {
    const RobotState s = logic.state();
    if (s == state) return;
    std::fprintf(log, "t_ms=%.3f event=state from=%s to=%s age_ms=%.3f\n", t_ms(t),
                 to_string(state), to_string(s), logic.age_ms(t));
    state = s;
  };

  std::int64_t sessions = 0;
  std::uint8_t buf[2048];
  while (!g_stop) {
    if (duration_s > 0 && (now_ns() - t0) * 1e-9 >= duration_s) break;
    pollfd p{fd, POLLIN, 0};
    ::poll(&p, 1, 2);  // 2 ms: the rule is applied at least every 2 ms
    for (;;) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
      if (n < 0) break;
      const std::int64_t t = now_ns();
      TargetPacket pkt;
      std::int64_t skipped = 0;
      DecodeError err = DecodeError::kOk;
      const auto verdict =
          logic.on_datagram(buf, static_cast<std::size_t>(n), t, pkt, skipped, err);
      switch (verdict) {
        case ReceiverLogic::Verdict::kBad:
          std::fprintf(log, "t_ms=%.3f event=bad reason=%s bytes=%zd\n", t_ms(t), to_string(err),
                       n);
          break;
        case ReceiverLogic::Verdict::kDuplicate:
          std::fprintf(log, "t_ms=%.3f event=duplicate seq=%llu\n", t_ms(t),
                       static_cast<unsigned long long>(pkt.sequence));
          break;
        case ReceiverLogic::Verdict::kLate:
          std::fprintf(log, "t_ms=%.3f event=late seq=%llu\n", t_ms(t),
                       static_cast<unsigned long long>(pkt.sequence));
          break;
        case ReceiverLogic::Verdict::kInvalid:
          std::fprintf(log, "t_ms=%.3f event=invalid seq=%llu reason=\"%s\"\n", t_ms(t),
                       static_cast<unsigned long long>(pkt.sequence), logic.last_invalid().c_str());
          break;
        case ReceiverLogic::Verdict::kStale:
          std::fprintf(log, "t_ms=%.3f event=stale session=%08x seq=%llu\n", t_ms(t), pkt.session,
                       static_cast<unsigned long long>(pkt.sequence));
          break;
        case ReceiverLogic::Verdict::kJump:
          std::fprintf(log, "t_ms=%.3f event=jump seq=%llu\n", t_ms(t),
                       static_cast<unsigned long long>(pkt.sequence));
          break;
        case ReceiverLogic::Verdict::kAccepted:
          if (logic.counters().sessions > sessions) {
            sessions = logic.counters().sessions;
            std::fprintf(log, "t_ms=%.3f event=session id=%08x first_seq=%llu\n", t_ms(t),
                         pkt.session, static_cast<unsigned long long>(pkt.sequence));
          }
          if (skipped > 0)
            std::fprintf(log, "t_ms=%.3f event=gap missing=%lld before_seq=%llu\n", t_ms(t),
                         static_cast<long long>(skipped),
                         static_cast<unsigned long long>(pkt.sequence));
          // One clock on loopback: the latency is meaningful there, not across machines.
          std::fprintf(log,
                       "t_ms=%.3f event=packet seq=%llu flags=0x%x target=%.6g,%.6g,%.6g,%.6g,"
                       "%.6g,%.6g latency_us=%.1f\n",
                       t_ms(t), static_cast<unsigned long long>(pkt.sequence), pkt.flags,
                       pkt.target[0], pkt.target[1], pkt.target[2], pkt.target[3], pkt.target[4],
                       pkt.target[5], (t - pkt.stamp_ns) * 1e-3);
          break;
      }
      log_state(t);
    }
    const std::int64_t t = now_ns();
    logic.update(t);
    log_state(t);
  }
  const auto& c = logic.counters();
  std::fprintf(log,
               "t_ms=%.3f event=summary datagrams=%lld accepted=%lld missing=%lld gaps=%lld "
               "late=%lld duplicates=%lld bad=%lld invalid=%lld stale=%lld jumps=%lld "
               "sessions=%lld holds=%lld stops=%lld state=%s\n",
               t_ms(now_ns()), static_cast<long long>(c.datagrams),
               static_cast<long long>(c.accepted), static_cast<long long>(c.missing),
               static_cast<long long>(c.gaps), static_cast<long long>(c.late),
               static_cast<long long>(c.duplicates), static_cast<long long>(c.bad),
               static_cast<long long>(c.invalid), static_cast<long long>(c.stale),
               static_cast<long long>(c.jumps), static_cast<long long>(c.sessions),
               static_cast<long long>(c.holds), static_cast<long long>(c.stops),
               to_string(logic.state()));
  if (log != stdout) std::fclose(log);
  std::printf(
      "received %lld datagrams: %lld accepted, %lld missing, %lld late, %lld duplicate, "
      "%lld bad, %lld invalid, %lld stale; %lld sessions, %lld holds, %lld stops\n",
      static_cast<long long>(c.datagrams), static_cast<long long>(c.accepted),
      static_cast<long long>(c.missing), static_cast<long long>(c.late),
      static_cast<long long>(c.duplicates), static_cast<long long>(c.bad),
      static_cast<long long>(c.invalid), static_cast<long long>(c.stale),
      static_cast<long long>(c.sessions), static_cast<long long>(c.holds),
      static_cast<long long>(c.stops));
  ::close(fd);
  return 0;
}

}  // namespace
