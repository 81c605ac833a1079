// The robot side of the link: socket, rule, log and state reports (robot_side.hpp).

#include "cubedagger/devices/robot_side.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace cubedagger::devices::link {
namespace {

class SteadyRobotClock : public RobotClock {
 public:
  std::int64_t now_ns() override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void wait_readable(int fd, int timeout_ms) override {
    pollfd p{fd, POLLIN, 0};
    if (timeout_ms > 0) ::poll(&p, 1, timeout_ms);
  }
};

bool is_loopback(const std::string& addr) {
  in_addr a{};
  return ::inet_pton(AF_INET, addr.c_str(), &a) == 1 && (ntohl(a.s_addr) >> 24) == 127;
}

unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }
long long ll(std::int64_t v) { return static_cast<long long>(v); }

}  // namespace

RobotClock& steady_robot_clock() {
  static SteadyRobotClock clock;
  return clock;
}

void check_robot_side_options(const RobotSideOptions& o) {
  if (o.key.insecure() && !o.insecure)
    throw std::invalid_argument(
        "no link key: give --key-file FILE, the key the studio reads too (make one with "
        "'cubedagger-robot-receiver --make-key FILE'), or --insecure to listen on the loopback "
        "only without authentication");
  if (o.insecure && !is_loopback(o.bind))
    throw std::invalid_argument("--insecure listens on the loopback only (127.0.0.1), not on " +
                                o.bind + ": give --key-file FILE to listen there");
}

RobotSide::RobotSide(const RobotSideOptions& options)
    : options_(options),
      clock_source_(options.clock ? options.clock : &steady_robot_clock()),
      logic_(options.rule, options.insecure ? LinkKey() : options.key) {
  check_robot_side_options(options_);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(options_.port));
  if (::inet_pton(AF_INET, options_.bind.c_str(), &addr.sin_addr) != 1)
    throw std::invalid_argument("--bind needs a numeric IPv4 address, got '" + options_.bind + "'");
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const std::string err = std::strerror(errno);
    if (fd_ >= 0) ::close(fd_);
    throw std::runtime_error("cannot listen on " + options_.bind + ":" +
                             std::to_string(options_.port) + ": " + err +
                             ": choose another --port or --bind");
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  t0_ = now_ns();
  logged_state_ = logic_.state();
}

RobotSide::~RobotSide() {
  if (fd_ >= 0) ::close(fd_);
}

RobotState RobotSide::pump(int timeout_ms) {
  clock_source_->wait_readable(fd_, timeout_ms);
  std::uint8_t buf[2048];
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n =
        ::recvfrom(fd_, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) break;
    on_datagram(buf, std::size_t(n), from, now_ns());
  }
  const std::int64_t t = now_ns();
  logic_.update(t);
  log_state(t);
  return logic_.state();
}

void RobotSide::on_datagram(const std::uint8_t* data, std::size_t size, const sockaddr_in& from,
                            std::int64_t t) {
  TargetPacket pkt;
  std::int64_t skipped = 0;
  DecodeError err = DecodeError::kOk;
  const auto verdict = logic_.on_datagram(data, size, t, pkt, skipped, err);
  FILE* log = options_.log;
  if (verdict == ReceiverLogic::Verdict::kUnproven) {
    // An authentic sender that has not heard this run's challenge: tell it (at most every
    // 50 ms, so that recorded datagrams played at the robot make little traffic).
    if (t - last_challenge_reply_ns_ >= 50'000'000) {
      last_challenge_reply_ns_ = t;
      send_state(from, last_measured_, t);
    }
  }
  if (verdict != ReceiverLogic::Verdict::kAccepted && verdict != ReceiverLogic::Verdict::kInvalid) {
    log_refused(verdict, pkt, err, t);
    log_state(t);
    return;
  }
  const bool new_peer = !have_peer_ || peer_.sin_addr.s_addr != from.sin_addr.s_addr ||
                        peer_.sin_port != from.sin_port;
  peer_ = from;
  have_peer_ = true;
  if (log && logic_.counters().sessions > sessions_logged_) {
    sessions_logged_ = logic_.counters().sessions;
    char addr[INET_ADDRSTRLEN] = "?";
    ::inet_ntop(AF_INET, &from.sin_addr, addr, sizeof addr);
    std::fprintf(log, "t_ms=%.3f event=session id=%08x first_seq=%llu link_id=%u from=%s:%d\n",
                 t_ms(t), pkt.session, ull(pkt.sequence), unsigned(pkt.link_id), addr,
                 int(ntohs(from.sin_port)));
  }
  if (new_peer) send_state(from, last_measured_, t);  // the new sender hears the robot at once
  if (log && verdict == ReceiverLogic::Verdict::kInvalid)
    std::fprintf(log, "t_ms=%.3f event=invalid seq=%llu reason=\"%s\"\n", t_ms(t),
                 ull(pkt.sequence), logic_.last_invalid().c_str());
  if (log && verdict == ReceiverLogic::Verdict::kAccepted) {
    if (skipped > 0)
      std::fprintf(log, "t_ms=%.3f event=gap missing=%lld before_seq=%llu\n", t_ms(t), ll(skipped),
                   ull(pkt.sequence));
    // One clock on loopback: the latency is meaningful there, not across machines.
    std::fprintf(log,
                 "t_ms=%.3f event=packet seq=%llu flags=0x%x target=%.6g,%.6g,%.6g,%.6g,"
                 "%.6g,%.6g latency_us=%.1f\n",
                 t_ms(t), ull(pkt.sequence), pkt.flags, pkt.target[0], pkt.target[1], pkt.target[2],
                 pkt.target[3], pkt.target[4], pkt.target[5], double(t - pkt.stamp_ns) * 1e-3);
  }
  log_state(t);
}

void RobotSide::log_refused(ReceiverLogic::Verdict verdict, const TargetPacket& pkt,
                            DecodeError err, std::int64_t t) {
  FILE* log = options_.log;
  if (!log) return;
  using V = ReceiverLogic::Verdict;
  // Refusals an attacker can cause at will are logged at most once a second, with the count.
  auto throttled = [&](Throttle& th, const char* event, const std::string& words) {
    if (th.last_ns != 0 && t - th.last_ns < 1'000'000'000) {
      ++th.suppressed;
      return;
    }
    std::fprintf(log, "t_ms=%.3f event=%s%s unlogged_since=%lld\n", t_ms(t), event, words.c_str(),
                 ll(th.suppressed));
    th.last_ns = t;
    th.suppressed = 0;
  };
  switch (verdict) {
    case V::kUnauthenticated:
      throttled(unauthenticated_log_, "unauthenticated", "");
      break;
    case V::kUnproven:
      throttled(unproven_log_, "unproven", " session=" + std::to_string(pkt.session));
      break;
    case V::kReplay:
      throttled(replay_log_, "replay", " seq=" + std::to_string(pkt.sequence));
      break;
    case V::kBad:
      std::fprintf(log, "t_ms=%.3f event=bad reason=%s\n", t_ms(t), to_string(err));
      break;
    case V::kDuplicate:
      std::fprintf(log, "t_ms=%.3f event=duplicate seq=%llu\n", t_ms(t), ull(pkt.sequence));
      break;
    case V::kLate:
      std::fprintf(log, "t_ms=%.3f event=late seq=%llu\n", t_ms(t), ull(pkt.sequence));
      break;
    case V::kStale:
      std::fprintf(log, "t_ms=%.3f event=stale session=%08x seq=%llu\n", t_ms(t), pkt.session,
                   ull(pkt.sequence));
      break;
    case V::kJump:
      std::fprintf(log, "t_ms=%.3f event=jump seq=%llu\n", t_ms(t), ull(pkt.sequence));
      break;
    case V::kAccepted:
    case V::kInvalid:
      break;
  }
}

void RobotSide::log_state(std::int64_t t) {
  const RobotState s = logic_.state();
  if (s == logged_state_) return;
  const RobotState from = logged_state_;
  logged_state_ = s;
  if (options_.log) {
    const std::string note = state_note ? state_note() : std::string();
    std::fprintf(options_.log, "t_ms=%.3f event=state from=%s to=%s age_ms=%.3f%s\n", t_ms(t),
                 to_string(from), to_string(s), logic_.age_ms(t), note.c_str());
    if (from == RobotState::kProtectiveStop)
      std::fprintf(options_.log, "t_ms=%.3f event=release releases=%lld\n", t_ms(t),
                   ll(logic_.counters().releases));
  }
  if (on_state) on_state(from, s, t);
}

void RobotSide::send_state(const sockaddr_in& to, const std::array<double, 6>& pose,
                           std::int64_t stamp) {
  StatePacket s;
  s.state = logic_.state();
  s.standing = logic_.standing();
  s.follows = logic_.counters().sessions > 0 ? logic_.session() : 0;
  s.sequence = report_sequence_++;
  s.stamp_ns = stamp;
  s.pose = pose;
  s.challenge = logic_.challenge();
  s.timestamp = clock_.next();
  const auto bytes = encode(s, logic_.key());
  if (::sendto(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
               reinterpret_cast<const sockaddr*>(&to), sizeof to) == ssize_t(bytes.size()))
    ++reports_sent_;
}

void RobotSide::report(const std::array<double, 6>& measured, std::int64_t stamp_ns, bool known) {
  last_measured_ = measured;
  if (known) logic_.set_measured(measured);
  if (have_peer_) send_state(peer_, measured, stamp_ns);
}

std::string RobotSide::summary_words() const {
  const auto& c = logic_.counters();
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "datagrams=%lld accepted=%lld missing=%lld gaps=%lld late=%lld duplicates=%lld "
                "bad=%lld unauthenticated=%lld unproven=%lld replayed=%lld invalid=%lld "
                "stale=%lld jumps=%lld sessions=%lld holds=%lld stops=%lld releases=%lld "
                "reports=%lld state=%s",
                ll(c.datagrams), ll(c.accepted), ll(c.missing), ll(c.gaps), ll(c.late),
                ll(c.duplicates), ll(c.bad), ll(c.unauthenticated), ll(c.unproven), ll(c.replayed),
                ll(c.invalid), ll(c.stale), ll(c.jumps), ll(c.sessions), ll(c.holds), ll(c.stops),
                ll(c.releases), ll(reports_sent_), to_string(logic_.state()));
  return buf;
}

void RobotSide::log_header(const std::string& program, const std::string& extra_words) const {
  if (!options_.log) return;
  std::fprintf(options_.log, "# %s protocol=%u port=%d hold_ms=%g stop_ms=%g%s key=%s\n",
               program.c_str(), unsigned(kVersion), port_, options_.rule.hold_after_ms,
               options_.rule.stop_after_ms, extra_words.c_str(),
               options_.insecure ? "insecure" : "file");
}

void RobotSide::log_summary(const std::string& extra_words) const {
  if (!options_.log) return;
  std::fprintf(options_.log, "t_ms=%.3f event=summary %s%s\n", t_ms(now_ns()),
               summary_words().c_str(), extra_words.c_str());
}

std::string RobotSide::summary_sentence() const {
  const auto& c = logic_.counters();
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "received %lld datagrams: %lld accepted, %lld missing, %lld late, %lld duplicate, "
                "%lld bad, %lld unauthenticated, %lld unproven, %lld replayed, %lld invalid, "
                "%lld stale; %lld sessions, %lld holds, %lld stops, %lld releases; %lld state "
                "reports sent",
                ll(c.datagrams), ll(c.accepted), ll(c.missing), ll(c.late), ll(c.duplicates),
                ll(c.bad), ll(c.unauthenticated), ll(c.unproven), ll(c.replayed), ll(c.invalid),
                ll(c.stale), ll(c.sessions), ll(c.holds), ll(c.stops), ll(c.releases),
                ll(reports_sent_));
  return buf;
}

}  // namespace cubedagger::devices::link
