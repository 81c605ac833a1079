// Robot link: packet coding, the receiver's rule with a simulated clock, the non-blocking sender,
// and the reference receiver program behind a lossy loopback proxy.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/devices/robot_link.hpp"

using namespace cubedagger::devices;
using namespace cubedagger::devices::link;

#ifndef CUBEDAGGER_ROBOT_RECEIVER
#error "CUBEDAGGER_ROBOT_RECEIVER must name the receiver program"
#endif

namespace {

constexpr std::int64_t kMs = 1'000'000;

std::array<std::uint8_t, kPacketSize> packet(std::uint64_t seq, std::uint16_t flags = 0,
                                             double x = 0.0, std::uint32_t session = 7) {
  TargetPacket p;
  p.session = session;
  p.sequence = seq;
  p.stamp_ns = 1234;
  p.target = {x, 0.2, 0.3, -0.1, -0.2, 3.0};
  p.flags = flags;
  return encode(p);
}

TEST(RobotLinkPacket, RoundTripsAndRejectsDamage) {
  // The standard CRC-32 check value.
  const char* check = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(check), 9), 0xCBF43926u);

  TargetPacket p;
  p.sequence = 0x0102030405060708ull;
  p.stamp_ns = -5;
  p.target = {1.5, -2.25, 1e-9, 3.14159, -0.0, 1e300};
  p.flags = kFlagProtectiveStop | kFlagEndOfStream;
  p.session = 0xA1B2C3D4u;
  auto b = encode(p);
  ASSERT_EQ(b.size(), 80u);
  EXPECT_EQ(b[0], 'C');
  EXPECT_EQ(b[1], 'D');
  EXPECT_EQ(b[2], 'R');
  EXPECT_EQ(b[3], 'L');
  EXPECT_EQ(b[4], 2);  // version, little-endian
  EXPECT_EQ(b[8], 8);  // sequence, little-endian
  EXPECT_EQ(b[15], 1);
  EXPECT_EQ(b[72], 0xD4);  // session, little-endian
  TargetPacket q;
  ASSERT_EQ(decode(b.data(), b.size(), q), DecodeError::kOk);
  EXPECT_EQ(q.sequence, p.sequence);
  EXPECT_EQ(q.stamp_ns, p.stamp_ns);
  EXPECT_EQ(q.target, p.target);
  EXPECT_EQ(q.flags, p.flags);
  EXPECT_EQ(q.session, p.session);

  auto bad = b;
  bad[30] ^= 0x10;
  EXPECT_EQ(decode(bad.data(), bad.size(), q), DecodeError::kCrc);
  bad = b;
  bad[0] = 'X';
  EXPECT_EQ(decode(bad.data(), bad.size(), q), DecodeError::kMagic);
  bad = b;
  bad[4] = 1;  // version 1 had no session: refused
  EXPECT_EQ(decode(bad.data(), bad.size(), q), DecodeError::kVersion);
  EXPECT_EQ(decode(b.data(), 79, q), DecodeError::kSize);
  EXPECT_STREQ(to_string(DecodeError::kCrc), "crc");
}

TEST(RobotLinkRule, GapsReorderingAndDuplicatesAreCounted) {
  ReceiverLogic r;
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  auto feed = [&](std::uint64_t seq, std::int64_t t) {
    const auto b = packet(seq, 0, static_cast<double>(seq) * 1e-3);
    return r.on_datagram(b.data(), b.size(), t, p, skipped, err);
  };
  EXPECT_EQ(feed(0, 0), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(feed(1, 1 * kMs), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(feed(4, 2 * kMs), ReceiverLogic::Verdict::kAccepted);  // 2 and 3 missing
  EXPECT_EQ(skipped, 2);
  EXPECT_EQ(feed(3, 3 * kMs), ReceiverLogic::Verdict::kLate);  // 3 arrives after 4
  EXPECT_EQ(feed(3, 4 * kMs), ReceiverLogic::Verdict::kDuplicate);
  EXPECT_EQ(feed(4, 5 * kMs), ReceiverLogic::Verdict::kDuplicate);
  EXPECT_EQ(feed(5, 6 * kMs), ReceiverLogic::Verdict::kAccepted);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.005);  // a late packet never moves the robot back
  const auto& c = r.counters();
  EXPECT_EQ(c.accepted, 4);
  EXPECT_EQ(c.gaps, 1);
  EXPECT_EQ(c.missing, 1);  // 2 is still missing, 3 came late
  EXPECT_EQ(c.late, 1);
  EXPECT_EQ(c.duplicates, 2);
  auto b = packet(6);
  b[40] ^= 1;
  EXPECT_EQ(r.on_datagram(b.data(), b.size(), 7 * kMs, p, skipped, err),
            ReceiverLogic::Verdict::kBad);
  EXPECT_EQ(err, DecodeError::kCrc);
  EXPECT_EQ(r.counters().bad, 1);
  // A jump far beyond the duplicate window.
  EXPECT_EQ(feed(1000, 8 * kMs), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(skipped, 994);
  EXPECT_EQ(feed(5, 9 * kMs), ReceiverLogic::Verdict::kLate);
}

TEST(RobotLinkRule, HoldsAfter100msAndStopsAfter500ms) {
  ReceiverLogic r;
  EXPECT_EQ(r.update(0), RobotState::kWaiting);
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  const auto b = packet(0, 0, 0.7);
  const std::int64_t t0 = 10 * kMs;
  r.on_datagram(b.data(), b.size(), t0, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kTracking);
  EXPECT_EQ(r.update(t0 + 99 * kMs), RobotState::kTracking);
  EXPECT_EQ(r.update(t0 + 100 * kMs), RobotState::kHolding);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.7);  // holds the last target
  EXPECT_EQ(r.update(t0 + 499 * kMs), RobotState::kHolding);
  EXPECT_EQ(r.update(t0 + 500 * kMs), RobotState::kStopped);
  EXPECT_EQ(r.update(t0 + 5000 * kMs), RobotState::kStopped);
  EXPECT_EQ(r.counters().holds, 1);
  EXPECT_EQ(r.counters().stops, 1);
  // Fresh commands resume tracking.
  const auto b1 = packet(1, 0, 0.1);
  r.on_datagram(b1.data(), b1.size(), t0 + 5001 * kMs, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kTracking);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.1);
}

TEST(RobotLinkRule, FlagsStopHoldAndEnd) {
  ReceiverLogic r;
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  auto b = packet(0, 0, 0.5);
  r.on_datagram(b.data(), b.size(), 0, p, skipped, err);
  b = packet(1, kFlagProtectiveStop, 0.9);
  r.on_datagram(b.data(), b.size(), kMs, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kProtectiveStop);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.5);  // the target of a stop packet is not taken
  EXPECT_EQ(r.update(2000 * kMs), RobotState::kProtectiveStop);  // stays stopped
  b = packet(2, kFlagHold, 0.9);
  r.on_datagram(b.data(), b.size(), 2001 * kMs, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kHolding);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.5);
  b = packet(3, 0, 0.2);
  r.on_datagram(b.data(), b.size(), 2002 * kMs, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kTracking);
  b = packet(4, kFlagEndOfStream, 0.2);
  r.on_datagram(b.data(), b.size(), 2003 * kMs, p, skipped, err);
  EXPECT_EQ(r.state(), RobotState::kStopped);
  ReceiverLogic::Rule backwards;
  backwards.hold_after_ms = 500;
  backwards.stop_after_ms = 100;
  EXPECT_THROW(ReceiverLogic{backwards}, std::invalid_argument);
}

TEST(RobotLinkRule, RefusesNonFiniteAndOutOfRangeTargetsAndHolds) {
  ReceiverLogic r;
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  auto b = packet(0, 0, 0.5);
  ASSERT_EQ(r.on_datagram(b.data(), b.size(), 0, p, skipped, err),
            ReceiverLogic::Verdict::kAccepted);
  std::uint64_t seq = 1;
  for (double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL, 1e300, 5.01}) {
    b = packet(seq, 0, bad);  // a valid CRC around a target the robot must not take
    EXPECT_EQ(r.on_datagram(b.data(), b.size(), std::int64_t(seq) * kMs, p, skipped, err),
              ReceiverLogic::Verdict::kInvalid)
        << bad;
    EXPECT_EQ(r.state(), RobotState::kHolding) << bad;  // at once, not after 100 ms
    EXPECT_DOUBLE_EQ(r.commanded()[0], 0.5) << bad;     // the last good target is held
    EXPECT_NE(r.last_invalid().find("x = "), std::string::npos) << r.last_invalid();
    ++seq;
  }
  EXPECT_EQ(r.counters().invalid, 5);
  EXPECT_EQ(r.counters().missing, 0);  // refused, not lost
  b = packet(seq, 0, 0.25);
  EXPECT_EQ(r.on_datagram(b.data(), b.size(), std::int64_t(seq) * kMs, p, skipped, err),
            ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(r.state(), RobotState::kTracking);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.25);
  // A hold or stop datagram's target is ignored, so it is not judged.
  b = packet(seq + 1, kFlagHold, std::nan(""));
  EXPECT_EQ(r.on_datagram(b.data(), b.size(), 20 * kMs, p, skipped, err),
            ReceiverLogic::Verdict::kAccepted);
  // Custom limits, and limits that make no sense.
  ReceiverLogic::Rule rule;
  rule.limits.upper[0] = 0.3;
  ReceiverLogic tight(rule);
  b = packet(0, 0, 0.31);
  EXPECT_EQ(tight.on_datagram(b.data(), b.size(), 0, p, skipped, err),
            ReceiverLogic::Verdict::kInvalid);
  rule.limits.lower[2] = std::nan("");
  EXPECT_THROW(ReceiverLogic{rule}, std::invalid_argument);
}

TEST(RobotLinkRule, SequenceWrapsAndAStrayHugeSequenceCannotBlockTheStream) {
  ReceiverLogic r;
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  auto feed = [&](std::uint64_t seq, std::int64_t t, double x = 0.1) {
    const auto b = packet(seq, 0, x);
    return r.on_datagram(b.data(), b.size(), t, p, skipped, err);
  };
  constexpr std::uint64_t kMax = ~std::uint64_t{0};
  for (std::uint64_t s = 0; s < 6; ++s) EXPECT_EQ(feed(s, 0), ReceiverLogic::Verdict::kAccepted);
  // One datagram numbered 2^64-1 is behind 5 modulo 2^64: it is late and changes nothing.
  EXPECT_EQ(feed(kMax, kMs, 0.9), ReceiverLogic::Verdict::kLate);
  // One far ahead is refused as implausible, and the real stream goes on.
  EXPECT_EQ(feed(5 + (std::uint64_t{1} << 40), kMs, 0.9), ReceiverLogic::Verdict::kJump);
  for (std::uint64_t s = 6; s < 100; ++s)
    EXPECT_EQ(feed(s, 2 * kMs), ReceiverLogic::Verdict::kAccepted) << s;
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.1);
  EXPECT_EQ(r.counters().late, 1);
  EXPECT_EQ(r.counters().jumps, 1);
  EXPECT_EQ(r.counters().missing, 0);

  // A real wrap-around: 2^64-2, 2^64-1, 0, 1 in order, with no gap.
  ReceiverLogic w;
  for (std::uint64_t s : {kMax - 1, kMax, std::uint64_t{0}, std::uint64_t{1}}) {
    const auto b = packet(s, 0, 0.2);
    EXPECT_EQ(w.on_datagram(b.data(), b.size(), 0, p, skipped, err),
              ReceiverLogic::Verdict::kAccepted)
        << s;
  }
  EXPECT_EQ(w.counters().missing, 0);
  EXPECT_EQ(w.counters().gaps, 0);

  // After a silence stop the stream starts over wherever it now is.
  EXPECT_EQ(r.update(700 * kMs), RobotState::kStopped);
  EXPECT_EQ(feed(1u << 30, 701 * kMs, 0.3), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(r.state(), RobotState::kTracking);
}

TEST(RobotLinkRule, ARestartedSenderIsFollowedAndTheOldOneIsIgnored) {
  ReceiverLogic r;
  TargetPacket p;
  std::int64_t skipped;
  DecodeError err;
  auto feed = [&](std::uint32_t session, std::uint64_t seq, double x) {
    const auto b = packet(seq, 0, x, session);
    return r.on_datagram(b.data(), b.size(), 0, p, skipped, err);
  };
  for (std::uint64_t s = 0; s < 50; ++s)
    ASSERT_EQ(feed(11, s, 0.1), ReceiverLogic::Verdict::kAccepted);
  // The sender restarts: a new session, sequence from 0 again, accepted at once.
  EXPECT_EQ(feed(22, 0, 0.2), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(r.session(), 22u);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.2);
  EXPECT_EQ(feed(22, 1, 0.3), ReceiverLogic::Verdict::kAccepted);
  EXPECT_EQ(r.counters().missing, 0);
  // A late datagram of the old sender never moves the robot back.
  EXPECT_EQ(feed(11, 50, 0.9), ReceiverLogic::Verdict::kStale);
  EXPECT_DOUBLE_EQ(r.commanded()[0], 0.3);
  EXPECT_EQ(r.counters().sessions, 2);
  EXPECT_EQ(r.counters().stale, 1);
}

// A UDP socket on 127.0.0.1 with a kernel-chosen port.
int bound_udp(std::uint16_t* port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return -1;
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *port = ntohs(a.sin_port);
  return fd;
}

TEST(RobotLinkSender, NeverBlocksAndSaysWhenNobodyListens) {
  std::uint16_t port;
  const int probe = bound_udp(&port);
  ASSERT_GE(probe, 0);
  ::close(probe);  // now nobody listens on `port`
  RobotLinkSender s("127.0.0.1", port);
  EXPECT_EQ(s.status().health, Health::kConnecting);
  for (int i = 0; i < 5; ++i) s.send({0, 0, 0, 0, 0, 0});
  EXPECT_GT(s.refused(), 0);
  EXPECT_EQ(s.status().health, Health::kDisconnected);
  EXPECT_NE(s.status().message.find("nobody listens at 127.0.0.1:" + std::to_string(port)),
            std::string::npos)
      << s.status().message;
  EXPECT_NE(s.status().message.find("cubedagger-robot-receiver"), std::string::npos);
  EXPECT_EQ(s.next_sequence(), 5u);

  // A receiver that never reads: the sender keeps returning at once.
  std::uint16_t port2;
  const int sink = bound_udp(&port2);
  RobotLinkSender s2("127.0.0.1", port2);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20000; ++i) s2.send({1, 2, 3, 4, 5, 6});
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(took_s, 5.0);  // 20000 sends; a blocking socket would hang here forever
  EXPECT_EQ(s2.sent() + s2.would_block(), 20000);
  EXPECT_TRUE(s2.status().ok()) << s2.status().message;
  ::close(sink);

  EXPECT_THROW(RobotLinkSender("robot.local", 5000), std::invalid_argument);
  EXPECT_THROW(RobotLinkSender("127.0.0.1", 0), std::invalid_argument);
}

TEST(RobotLinkSender, RefusesBadTargetsSendsAHoldAndDrawsASessionPerStart) {
  std::uint16_t port;
  const int rx = bound_udp(&port);
  ASSERT_GE(rx, 0);
  TargetLimits limits;
  limits.upper[2] = 0.55;
  RobotLinkSender s("127.0.0.1", port, limits);
  RobotLinkSender restarted("127.0.0.1", port, limits);
  EXPECT_NE(s.session(), 0u);
  EXPECT_NE(s.session(), restarted.session());
  auto receive = [&](TargetPacket& out) {
    pollfd pf{rx, POLLIN, 0};
    if (::poll(&pf, 1, 1000) != 1) return false;
    std::uint8_t b[256];
    const ssize_t n = ::recv(rx, b, sizeof b, 0);
    return n > 0 && decode(b, std::size_t(n), out) == DecodeError::kOk;
  };
  TargetPacket got;
  EXPECT_EQ(s.send({0.1, 0, 0.4, 0, 0, 0}), RobotLinkSender::Result::kSent);
  ASSERT_TRUE(receive(got));
  EXPECT_EQ(got.session, s.session());
  EXPECT_EQ(got.flags, 0);
  for (double bad : {std::nan(""), HUGE_VAL, 0.56}) {
    EXPECT_EQ(s.send({0.1, 0, bad, 0, 0, 0}), RobotLinkSender::Result::kInvalidTarget);
    ASSERT_TRUE(receive(got));
    EXPECT_EQ(got.flags, kFlagHold);  // the robot is told to hold instead
    for (double v : got.target) EXPECT_EQ(v, 0.0);
    EXPECT_EQ(s.status().health, Health::kFailed);
    EXPECT_NE(s.status().message.find("z = "), std::string::npos) << s.status().message;
  }
  EXPECT_EQ(s.invalid(), 3);
  EXPECT_EQ(s.send({0.1, 0, 0.4, 0, 0, 0}), RobotLinkSender::Result::kSent);
  ASSERT_TRUE(receive(got));
  EXPECT_TRUE(s.status().ok()) << s.status().message;
  // The sequence wraps from 2^64-1 to 0.
  s.set_next_sequence(~std::uint64_t{0});
  s.send({0.1, 0, 0.4, 0, 0, 0});
  s.send({0.1, 0, 0.4, 0, 0, 0});
  ASSERT_TRUE(receive(got));
  EXPECT_EQ(got.sequence, ~std::uint64_t{0});
  ASSERT_TRUE(receive(got));
  EXPECT_EQ(got.sequence, 0u);
  ::close(rx);
  limits.lower[0] = 9;
  EXPECT_THROW(RobotLinkSender("127.0.0.1", port, limits), std::invalid_argument);
}

// Forwards datagrams to the receiver, dropping, duplicating, swapping and corrupting some of them
// by sequence number, and counting what it did.
class LossyProxy {
 public:
  explicit LossyProxy(std::uint16_t to_port) : to_port_(to_port) {
    fd_ = bound_udp(&port_);
    thread_ = std::thread([this] { run(); });
  }
  ~LossyProxy() {
    stop_ = true;
    thread_.join();
    ::close(fd_);
  }
  std::uint16_t port() const { return port_; }
  std::atomic<int> dropped{0}, duplicated{0}, swapped{0}, corrupted{0};

 private:
  void forward(const std::uint8_t* b, std::size_t n) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to_port_);
    ::sendto(fd_, b, n, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  void run() {
    std::vector<std::uint8_t> held;
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0) continue;
      std::uint8_t b[256];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) continue;
      TargetPacket pkt;
      if (decode(b, n, pkt) != DecodeError::kOk) continue;
      const std::uint64_t s = pkt.sequence;
      if (s == 50) {
        b[33] ^= 0xff;
        ++corrupted;
        forward(b, n);
      } else if (s % 10 == 3) {
        ++dropped;
      } else if (s % 23 == 5) {
        held.assign(b, b + n);  // sent after the next one
        ++swapped;
        continue;
      } else if (s % 17 == 0) {
        forward(b, n);
        forward(b, n);
        ++duplicated;
      } else {
        forward(b, n);
      }
      if (!held.empty()) {
        forward(held.data(), held.size());
        held.clear();
      }
    }
  }
  std::uint16_t to_port_, port_ = 0;
  int fd_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct Child {
  pid_t pid = -1;
  int out = -1;  // its standard output
};

Child spawn(const std::vector<std::string>& args) {
  int pipefd[2];
  if (::pipe(pipefd) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(pipefd[1], 1);
    ::close(pipefd[0]);
    ::close(pipefd[1]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(pipefd[1]);
  return {pid, pipefd[0]};
}

std::string read_line(int fd) {
  std::string line;
  char c;
  while (::read(fd, &c, 1) == 1 && c != '\n') line += c;
  return line;
}

// key=value fields of the log lines whose event is `event`.
std::vector<std::map<std::string, std::string>> events(const std::string& log,
                                                       const std::string& event) {
  std::vector<std::map<std::string, std::string>> out;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::map<std::string, std::string> kv;
    std::istringstream words(line);
    std::string w;
    while (words >> w) {
      const auto eq = w.find('=');
      if (eq != std::string::npos) kv[w.substr(0, eq)] = w.substr(eq + 1);
    }
    if (kv["event"] == event) out.push_back(kv);
  }
  return out;
}

TEST(RobotReceiverProgram, LogsLossReorderingDuplicatesAndAppliesTheRule) {
  const std::string log_path = "/tmp/cubedagger_robot_" + std::to_string(::getpid()) + ".log";
  Child rx = spawn({CUBEDAGGER_ROBOT_RECEIVER, "--port", "0", "--log", log_path});
  ASSERT_GT(rx.pid, 0);
  const std::string first = read_line(rx.out);
  ASSERT_EQ(first.rfind("listening on 127.0.0.1:", 0), 0u) << first;
  const auto port = static_cast<std::uint16_t>(std::stoi(first.substr(first.rfind(':') + 1)));

  int expected_packets = 0;
  {
    LossyProxy proxy(port);
    RobotLinkSender sender("127.0.0.1", proxy.port());
    auto stream = [&](int n, std::uint16_t last_flags) {
      for (int i = 0; i < n; ++i) {
        const double x = static_cast<double>(sender.next_sequence()) * 1e-3;
        sender.send({x, 0.25, 0.5, 0, 0, -1.0}, i == n - 1 ? last_flags : 0);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));  // 200 Hz
      }
    };
    stream(120, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(700));  // the sender goes quiet
    stream(20, kFlagEndOfStream);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    expected_packets = 140;
    ::kill(rx.pid, SIGTERM);
    int status = 0;
    ::waitpid(rx.pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    ::close(rx.out);

    std::ifstream f(log_path);
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string log = ss.str();
    std::remove(log_path.c_str());

    const auto summary = events(log, "summary");
    ASSERT_EQ(summary.size(), 1u) << log;
    const auto& s = summary[0];
    // The one corrupted datagram is counted bad, and its sequence number as missing.
    EXPECT_EQ(std::stoi(s.at("bad")), proxy.corrupted);
    EXPECT_EQ(std::stoi(s.at("missing")), proxy.dropped + proxy.corrupted);
    EXPECT_EQ(std::stoi(s.at("late")), proxy.swapped);
    EXPECT_EQ(std::stoi(s.at("duplicates")), proxy.duplicated);
    EXPECT_EQ(std::stoi(s.at("accepted")),
              expected_packets - proxy.dropped - proxy.corrupted - proxy.swapped);
    EXPECT_EQ(s.at("state"), "stopped");
    EXPECT_GT(proxy.dropped, 10);
    EXPECT_GT(proxy.duplicated, 3);
    EXPECT_GT(proxy.swapped, 3);

    // Every accepted packet is logged with its target.
    const auto packets = events(log, "packet");
    ASSERT_EQ(static_cast<int>(packets.size()), std::stoi(s.at("accepted")));
    EXPECT_EQ(packets[1].at("seq"), "1");
    EXPECT_EQ(packets[1].at("target"), "0.001,0.25,0.5,0,0,-1");
    EXPECT_EQ(events(log, "gap").size(), static_cast<std::size_t>(std::stoi(s.at("gaps"))));

    // The quiet period: hold after 100 ms, safe stop after 500 ms, never earlier; then tracking
    // again, and the end-of-stream flag stops it.
    const auto states = events(log, "state");
    std::vector<std::string> seq;
    for (const auto& st : states) seq.push_back(st.at("from") + ">" + st.at("to"));
    const std::vector<std::string> expected = {"waiting>tracking", "tracking>holding",
                                               "holding>stopped", "stopped>tracking",
                                               "tracking>stopped"};
    EXPECT_EQ(seq, expected) << log;
    if (seq == expected) {
      const double hold_age = std::stod(states[1].at("age_ms"));
      const double stop_age = std::stod(states[2].at("age_ms"));
      EXPECT_GE(hold_age, 100.0);
      EXPECT_LT(hold_age, 150.0);  // polled every 2 ms; slack for a loaded machine
      EXPECT_GE(stop_age, 500.0);
      EXPECT_LT(stop_age, 550.0);
    }
  }
}

TEST(RobotReceiverProgram, FollowsARestartedSenderAndRefusesBadTargets) {
  const std::string log_path = "/tmp/cubedagger_robot_s_" + std::to_string(::getpid()) + ".log";
  Child rx = spawn({CUBEDAGGER_ROBOT_RECEIVER, "--port", "0", "--log", log_path});
  ASSERT_GT(rx.pid, 0);
  const std::string first = read_line(rx.out);
  ASSERT_EQ(first.rfind("listening on 127.0.0.1:", 0), 0u) << first;
  const auto port = static_cast<std::uint16_t>(std::stoi(first.substr(first.rfind(':') + 1)));
  std::uint16_t own;
  const int raw = bound_udp(&own);  // a broken sender: valid CRC, bad target
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  to.sin_port = htons(port);
  {
    RobotLinkSender a("127.0.0.1", port);
    for (int i = 0; i < 20; ++i) a.send({0.1, 0, 0.4, 0, 0, 0});
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  RobotLinkSender b("127.0.0.1", port);  // the sender restarts: sequence from 0 again
  for (int i = 0; i < 20; ++i) {
    b.send({0.2, 0, 0.4, 0, 0, 0});
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  TargetPacket bad;
  bad.session = b.session();
  bad.sequence = b.next_sequence();
  bad.target = {std::nan(""), 0, 0.4, 0, 0, 0};
  const auto bytes = encode(bad);
  ::sendto(raw, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ::kill(rx.pid, SIGTERM);
  int status = 0;
  ::waitpid(rx.pid, &status, 0);
  ::close(rx.out);
  ::close(raw);
  std::ifstream f(log_path);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string log = ss.str();
  std::remove(log_path.c_str());
  const auto summary = events(log, "summary");
  ASSERT_EQ(summary.size(), 1u) << log;
  EXPECT_EQ(summary[0].at("sessions"), "2") << log;
  EXPECT_EQ(summary[0].at("accepted"), "40") << log;
  EXPECT_EQ(summary[0].at("late"), "0") << log;
  EXPECT_EQ(summary[0].at("invalid"), "1") << log;
  EXPECT_EQ(events(log, "session").size(), 2u) << log;
  const auto inv = events(log, "invalid");
  ASSERT_EQ(inv.size(), 1u) << log;
  EXPECT_NE(log.find("reason=\"x = nan is not finite\""), std::string::npos) << log;
  const auto states = events(log, "state");
  ASSERT_FALSE(states.empty());
  EXPECT_EQ(states.back().at("to"), "holding") << log;  // at once, on the bad target
}

std::string run_capture(const std::string& cmd, int* exit_code) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  std::string out;
  char buf[512];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = ::pclose(p);
  *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

TEST(RobotReceiverProgram, BadArgumentsAndBusyPortsAreExplained) {
  const std::string rx = CUBEDAGGER_ROBOT_RECEIVER;
  int code = 0;
  std::string out = run_capture(rx + " --port abc --log /dev/null", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--port expects an integer, got 'abc'"), std::string::npos) << out;
  out = run_capture(rx + " --log /dev/null", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("missing option --port"), std::string::npos) << out;
  out = run_capture(rx + " --port 0 --log /dev/null --hold-ms 600", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--hold-ms < --stop-ms"), std::string::npos) << out;
  out = run_capture(rx + " --port 0 --log /nonexistent-dir/x.log", &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("cannot write the log"), std::string::npos) << out;
  std::uint16_t port;
  const int busy = bound_udp(&port);
  out = run_capture(rx + " --port " + std::to_string(port) + " --log /dev/null", &code);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("cannot listen on 127.0.0.1:" + std::to_string(port)), std::string::npos)
      << out;
  EXPECT_NE(out.find("choose another --port"), std::string::npos) << out;
  ::close(busy);
  out = run_capture(rx + " --port 0 --log /dev/null --limits 1,2,3", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--limits needs 12 comma-separated numbers"), std::string::npos) << out;
  out = run_capture(rx + " --port 0 --log /dev/null --limits 1,0,0,0,0,0,0,1,1,1,1,1", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("lower < upper"), std::string::npos) << out;
  out = run_capture(rx + " --port 0 --log - --duration 0.05", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("event=summary datagrams=0"), std::string::npos) << out;
}

}  // namespace
