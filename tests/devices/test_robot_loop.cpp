// The robot programs' loop (devices/link robot_loop.hpp) on a robot side with a clock that moves
// only as the loop waits, fed by a genuine sender on a loopback socket: it steps at its rate
// without a burst after an overrun, applies the rule between its steps (hold and stop on time),
// keeps a protective stop latched until the release, and ends on its duration or its stop flag.

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdint>
#include <vector>

#include "cubedagger/devices/robot_link.hpp"
#include "cubedagger/devices/robot_loop.hpp"
#include "cubedagger/devices/robot_side.hpp"

using namespace cubedagger::devices::link;

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriod = std::int64_t(1e9 / 30);  // the loop's step at 30 Hz, ns

LinkKey test_key() {
  std::array<unsigned char, kKeySize> b{};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<unsigned char>(40 + i * 3);
  return LinkKey::from_bytes(b);
}

// Time stands still but for the loop's waits: a wait returns at once when a datagram is there
// and otherwise moves the time by its timeout. A datagram just sent (in_flight) is waited for
// in real time, so that a loaded machine's delivery takes no time on this clock.
class WaitClock : public RobotClock {
 public:
  std::int64_t now_ns() override { return t; }
  void wait_readable(int fd, int timeout_ms) override {
    pollfd p{fd, POLLIN, 0};
    const bool expected = in_flight;
    in_flight = false;
    if (::poll(&p, 1, expected ? 5000 : 0) > 0) return;
    t += timeout_ms * kMs;
    longest_wait_ms = std::max(longest_wait_ms, timeout_ms);
  }
  std::int64_t t = 5'000 * kMs;
  int longest_wait_ms = 0;
  bool in_flight = false;
};

// A genuine sender on its own loopback socket (an ephemeral port), answering the side's challenge.
class Sender {
 public:
  explicit Sender(const RobotSide& side, WaitClock& clock) : side_(side), clock_(clock) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    to_ = a;
    to_.sin_port = htons(static_cast<std::uint16_t>(side.port()));
  }
  ~Sender() { ::close(fd_); }
  void send(std::uint16_t flags = 0) {
    TargetPacket p;
    p.session = 11;
    p.sequence = sequence_++;
    p.target = kTarget;
    p.flags = flags;
    p.challenge = side_.logic().challenge();
    p.timestamp = ++timestamp_;
    const auto bytes = encode(p, test_key());
    ASSERT_EQ(
        ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&to_), sizeof to_),
        ssize_t(bytes.size()));
    clock_.in_flight = true;
  }
  static constexpr std::array<double, 6> kTarget{0.1, 0.0, 0.4, 0.0, 0.0, 0.0};

 private:
  const RobotSide& side_;
  WaitClock& clock_;
  int fd_ = -1;
  sockaddr_in to_{};
  std::uint64_t sequence_ = 0, timestamp_ = 1000;
};

struct Transition {
  RobotState to;
  std::int64_t t;
};

class RobotLoopTest : public ::testing::Test {
 protected:
  RobotSideOptions options(double hold_ms, double stop_ms) {
    RobotSideOptions o;
    o.key = test_key();
    o.rule.hold_after_ms = hold_ms;
    o.rule.stop_after_ms = stop_ms;
    o.clock = &clock_;
    return o;
  }
  WaitClock clock_;
};

TEST_F(RobotLoopTest, StepsAtItsRateWithoutABurstAfterAnOverrunAndEndsAfterItsDuration) {
  RobotSide side(options(100, 500));
  RobotLoop loop(side, 30);
  std::vector<std::int64_t> steps, pumps;
  loop.after_pump = [&](RobotState, std::int64_t t) { pumps.push_back(t); };
  loop.control_step = [&](std::int64_t t) {
    steps.push_back(t);
    if (steps.size() == 6) clock_.t += 100 * kMs;  // this step takes 100 ms: an overrun
  };
  const std::int64_t t0 = clock_.t;
  const volatile std::sig_atomic_t never = 0;
  loop.run(1.0, never);

  // The rule is applied at least every 2 ms; the one longer gap is the overrun.
  EXPECT_LE(clock_.longest_wait_ms, 2);
  int long_gaps = 0;
  for (std::size_t i = 1; i < pumps.size(); ++i) long_gaps += pumps[i] - pumps[i - 1] > 2 * kMs;
  EXPECT_EQ(long_gaps, 1);
  ASSERT_GE(steps.size(), 8u);
  // Before the overrun: one step per period from the start, each within 1 ms of its time.
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_GE(steps[k] - t0, std::int64_t(k) * kPeriod) << k;
    EXPECT_LT(steps[k] - t0, std::int64_t(k) * kPeriod + kMs) << k;
  }
  // After it: one step at once, then one per period from there (a burst would catch up).
  EXPECT_EQ(steps[6], steps[5] + 100 * kMs);
  for (std::size_t k = 7; k < steps.size(); ++k) {
    const std::int64_t due = steps[6] + std::int64_t(k - 6) * kPeriod;
    EXPECT_GE(steps[k], due) << k;
    EXPECT_LT(steps[k], due + kMs) << k;
  }
  EXPECT_EQ(loop.steps(), std::int64_t(steps.size()));
  // It ended after 1 s, within a wait, with the steps 1 s holds.
  EXPECT_GE(clock_.t - t0, 1000 * kMs);
  EXPECT_LE(clock_.t - t0, 1002 * kMs);
  EXPECT_EQ(steps.size(), 28u);  // 6 on time, 100 ms lost, then from 266.7 ms every period
}

TEST_F(RobotLoopTest, HoldsAndStopsOnTimeBetweenStepsAndLatchesAProtectiveStopUntilTheRelease) {
  // 90 ms and 450 ms after the last datagram fall between two 30 Hz steps: a loop that applied
  // the rule only at its steps would hold and stop late.
  RobotSide side(options(90, 450));
  Sender sender(side, clock_);
  std::vector<Transition> changes;
  side.on_state = [&](RobotState, RobotState to, std::int64_t t) { changes.push_back({to, t}); };
  RobotLoop loop(side, 30);
  std::vector<RobotState> at_step;
  std::int64_t silence = -1;  // when the last datagram before the silence was sent
  loop.control_step = [&](std::int64_t t) {
    const std::size_t k = at_step.size();
    at_step.push_back(side.logic().state());
    side.report(Sender::kTarget, t);  // the robot is where it is sent
    if (k >= 10 && k < 30) return;    // silence: hold, then stop
    sender.send(k == 35 ? kFlagProtectiveStop : k == 41 ? kFlagRelease : 0);
    if (k == 9) silence = t;
  };
  const volatile std::sig_atomic_t never = 0;
  loop.run(1.6, never);
  ASSERT_GE(at_step.size(), 46u);

  // Holding 90 ms after the silence began, stopped 450 ms after, each within 2 ms.
  std::int64_t hold = -1, stop = -1;
  for (const auto& c : changes) {
    if (c.t > silence && hold < 0 && c.to == RobotState::kHolding) hold = c.t;
    if (c.t > silence && stop < 0 && c.to == RobotState::kStopped) stop = c.t;
  }
  ASSERT_GE(silence, 0);
  ASSERT_GE(hold, 0);
  ASSERT_GE(stop, 0);
  EXPECT_GE(hold - silence, 90 * kMs);
  EXPECT_LE(hold - silence, 92 * kMs);
  EXPECT_GE(stop - silence, 450 * kMs);
  EXPECT_LE(stop - silence, 452 * kMs);

  EXPECT_EQ(at_step[5], RobotState::kTracking);
  EXPECT_EQ(at_step[29], RobotState::kStopped);
  EXPECT_EQ(at_step[33], RobotState::kTracking);  // commands again after the stop
  // The protective stop of step 35 holds through the targets of steps 36..41 until the release.
  for (std::size_t k = 36; k <= 41; ++k) EXPECT_EQ(at_step[k], RobotState::kProtectiveStop) << k;
  EXPECT_NE(at_step[42], RobotState::kProtectiveStop);
  EXPECT_EQ(at_step[44], RobotState::kTracking);
  EXPECT_EQ(side.logic().counters().releases, 1);
  EXPECT_EQ(side.logic().counters().stops, 1);
}

TEST_F(RobotLoopTest, EndsWhenItsStopFlagIsSetAndTheSignalsSetIt) {
  RobotSide side(options(100, 500));
  RobotLoop loop(side, 30);
  volatile std::sig_atomic_t stop = 0;
  loop.control_step = [&](std::int64_t) {
    if (loop.steps() == 4) stop = 1;
  };
  const std::int64_t t0 = clock_.t;
  loop.run(0, stop);  // no duration: only the flag ends it
  EXPECT_EQ(loop.steps(), 4);
  EXPECT_LT(clock_.t - t0, 3 * kPeriod + 2 * kMs);

  const volatile std::sig_atomic_t& signalled = stop_on_signals();
  EXPECT_EQ(signalled, 0);
  ASSERT_EQ(::raise(SIGTERM), 0);
  EXPECT_EQ(signalled, 1);
  RobotLoop after(side, 30);
  after.run(0, signalled);  // set already: not one step
  EXPECT_EQ(after.steps(), 0);
}

}  // namespace
