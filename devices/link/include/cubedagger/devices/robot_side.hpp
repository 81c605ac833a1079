#pragma once
// The robot side of the link, shared by cubedagger-robot-receiver and cubedagger-scoop-server:
// the UDP socket, the receiver's rule (ReceiverLogic), the log, and the robot's state reports
// sent back to the sender it follows (docs/devices.md, "Robot side").

#include <netinet/in.h>

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>

#include "cubedagger/devices/robot_link.hpp"

namespace cubedagger::devices::link {

/// The robot side's time: its steady clock and its wait for a datagram. The real one
/// (steady_robot_clock) reads CLOCK_MONOTONIC and polls the socket; a test's may move its time
/// by the wait instead.
class RobotClock {
 public:
  virtual ~RobotClock() = default;
  /// Nanoseconds on the robot's steady clock.
  virtual std::int64_t now_ns() = 0;
  /// Waits up to `timeout_ms` (ms) for a datagram on the socket `fd`; at once when one is there.
  virtual void wait_readable(int fd, int timeout_ms) = 0;
};
/// CLOCK_MONOTONIC (std::chrono::steady_clock) and poll(2).
RobotClock& steady_robot_clock();

struct RobotSideOptions {
  std::string bind = "127.0.0.1";  ///< numeric IPv4 address
  int port = 0;                    ///< 0: any free port
  /// The link key; an insecure key (LinkKey()) is taken only with `insecure`, and then only on
  /// a loopback address.
  LinkKey key;
  bool insecure = false;
  ReceiverLogic::Rule rule;
  FILE* log = nullptr;          ///< nullptr: no log
  RobotClock* clock = nullptr;  ///< nullptr: steady_robot_clock()
};

/// Refuses options a robot must not run with: std::invalid_argument naming the option and the
/// fix (no key without --insecure; --insecure on an address other than the loopback).
void check_robot_side_options(const RobotSideOptions& options);

class RobotSide {
 public:
  /// Binds the socket. Throws std::runtime_error ("cannot listen on ADDR:PORT: ...: choose
  /// another --port or --bind") and std::invalid_argument (check_robot_side_options).
  explicit RobotSide(const RobotSideOptions& options);
  ~RobotSide();
  RobotSide(const RobotSide&) = delete;
  RobotSide& operator=(const RobotSide&) = delete;

  int port() const { return port_; }
  /// The robot side's clock (ns), the one its log and its rule read.
  std::int64_t now_ns() const { return clock_source_->now_ns(); }
  /// Waits up to `timeout_ms` for a datagram, takes every one that arrived (logging each), then
  /// applies the rule at the current time. Returns the state after it.
  RobotState pump(int timeout_ms);
  /// Sends the robot's state with its measured pose (stamp: robot's steady clock, ns) to the
  /// sender it follows; nothing before a sender was followed. `known` false: the robot does not
  /// know where it is yet (a model robot before its first target), so the step limit waits.
  void report(const std::array<double, 6>& measured, std::int64_t stamp_ns, bool known = true);
  /// Called on every change of state, after the rule's log line is written (`from`, `to`,
  /// steady-clock time); `state_note` adds words to that line (" pose=...").
  std::function<void(RobotState from, RobotState to, std::int64_t now_ns)> on_state;
  std::function<std::string()> state_note;

  ReceiverLogic& logic() { return logic_; }
  const ReceiverLogic& logic() const { return logic_; }
  /// Milliseconds since the robot side started, for log lines.
  double t_ms(std::int64_t now_ns) const { return double(now_ns - t0_) * 1e-6; }
  /// The counters as key=value words ("datagrams=... accepted=... ... state=...").
  std::string summary_words() const;
  /// The log's first line: "# PROGRAM protocol=... port=... hold_ms=... stop_ms=...<extra_words>
  /// key=file|insecure" (nothing without a log).
  void log_header(const std::string& program, const std::string& extra_words = "") const;
  /// The log's last line: "t_ms=... event=summary <summary_words()><extra_words>".
  void log_summary(const std::string& extra_words = "") const;
  /// The counters in a sentence, for standard output at the end.
  std::string summary_sentence() const;
  std::int64_t reports_sent() const { return reports_sent_; }

 private:
  void on_datagram(const std::uint8_t* data, std::size_t size, const sockaddr_in& from,
                   std::int64_t now_ns);
  void log_refused(ReceiverLogic::Verdict verdict, const TargetPacket& packet, DecodeError error,
                   std::int64_t now_ns);
  void log_state(std::int64_t now_ns);
  void send_state(const sockaddr_in& to, const std::array<double, 6>& pose, std::int64_t stamp);

  RobotSideOptions options_;
  RobotClock* clock_source_;
  ReceiverLogic logic_;
  int fd_ = -1;
  int port_ = 0;
  std::int64_t t0_ = 0;
  RobotState logged_state_ = RobotState::kWaiting;
  std::int64_t sessions_logged_ = 0;
  bool have_peer_ = false;
  sockaddr_in peer_{};  // the followed sender's address
  LinkClock clock_;
  std::uint64_t report_sequence_ = 0;
  std::int64_t reports_sent_ = 0;
  std::int64_t last_challenge_reply_ns_ = 0;
  std::array<double, 6> last_measured_{};
  // Refused datagrams are logged at most once a second per kind, with the count in between.
  struct Throttle {
    std::int64_t last_ns = 0;
    std::int64_t suppressed = 0;
  };
  Throttle unauthenticated_log_, unproven_log_, replay_log_;
};

}  // namespace cubedagger::devices::link
