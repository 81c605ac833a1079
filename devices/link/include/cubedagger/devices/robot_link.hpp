#pragma once
// The robot link: the 6-D target pose streamed at the control rate over UDP, one self-contained
// datagram per control step, and the robot's state streamed back the same way (protocol in
// docs/devices.md, "Robot link"). Every datagram is authenticated with a key the two ends share
// (LinkKey) and carries a timestamp that must grow, so that nobody without the key can command
// the robot and a recorded datagram cannot be played again. The sender never blocks the control
// loop; the receiver side's rule is: hold the last target when commands stop for 100 ms, go to a
// safe stop at 500 ms; a protective stop latches until an explicit release.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "cubedagger/devices/link_key.hpp"
#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices::link {

/// Datagram layout, version 3 (all fields little-endian, 127 bytes), both directions:
///   0  u32 magic: "CDRL" (43 44 52 4C) a target, "CDRS" (43 44 52 53) a robot state
///   4  u16 version (3)   6 u16 flags (target), or the robot state (bits 0..7; bit 8: standing)
///   8  u64 sequence (starts at 0, +1 per datagram, wraps)  16 i64 sender steady-clock stamp (ns)
///   24 6 x f64 target, or the robot's measured pose (x y z in m, rx ry rz in rad)
///   72 u32 session: the sender's (target), the session the robot follows (state; 0: none)
///   76 u64 challenge: the robot's challenge that the target answers, or that the robot issues
///   84 u32 CRC-32 (IEEE 802.3) of bytes 0..83
///   88 u8 link id   89 u48 timestamp (10 us units since 2015-01-01 UTC, grows on every datagram)
///   95 32 bytes MAC: crypto_auth (HMAC-SHA-512-256) with the link key of bytes 0..94
constexpr std::uint32_t kMagic = 0x4C524443u;       // "CDRL"
constexpr std::uint32_t kStateMagic = 0x53524443u;  // "CDRS"
constexpr std::uint16_t kVersion = 3;
constexpr std::size_t kSignedSize = 95;  ///< bytes covered by the MAC
constexpr std::size_t kMacSize = 32;
constexpr std::size_t kPacketSize = kSignedSize + kMacSize;
/// Timestamps are 48 bits wide.
constexpr std::uint64_t kTimestampMask = (std::uint64_t{1} << 48) - 1;

enum Flags : std::uint16_t {
  kFlagProtectiveStop = 1u << 0,  ///< stop now; latched on the robot until kFlagRelease
  kFlagHold = 1u << 1,            ///< hold the current target (pause); the target field is ignored
  kFlagEndOfStream = 1u << 2,     ///< last packet of a session: safe stop, not a fault
  kFlagRelease = 1u << 3,         ///< the operator released the protective stop
};

struct TargetPacket {
  std::uint32_t session = 0;  ///< the sender's session id: a restarted sender draws a new one
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 6> target{};
  std::uint16_t flags = 0;
  std::uint64_t challenge = 0;  ///< the robot's challenge this datagram answers
  std::uint8_t link_id = 0;
  std::uint64_t timestamp = 0;  ///< 48 bits, 10 us units since 2015-01-01
};

/// What the robot does with the stream (the reference receiver's rule).
enum class RobotState : std::uint16_t {
  kWaiting = 0,         ///< no command received yet: stand still
  kTracking = 1,        ///< commands are fresh: track the newest target ("following")
  kHolding = 2,         ///< no command for hold_after_ms, or a hold: hold the last target
  kStopped = 3,         ///< no command for stop_after_ms (or end of stream): safe stop
  kProtectiveStop = 4,  ///< a protective stop, latched until an explicit release
};
const char* to_string(RobotState s);

/// The robot's state as it streams it back at the control rate.
struct StatePacket {
  RobotState state = RobotState::kWaiting;
  /// The robot has no target to hold (before its first, after a stop): it stands where it is
  /// measured, and the next target must step from there.
  bool standing = true;
  std::uint32_t follows = 0;  ///< the session whose targets the robot takes (0: none yet)
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;     ///< robot's steady clock when the pose was measured
  std::array<double, 6> pose{};  ///< measured (physical units)
  std::uint64_t challenge = 0;   ///< what a sender must answer to be followed
  std::uint8_t link_id = 0;
  std::uint64_t timestamp = 0;
};

enum class DecodeError { kOk, kSize, kAuth, kMagic, kVersion, kCrc };
const char* to_string(DecodeError e);

std::array<std::uint8_t, kPacketSize> encode(const TargetPacket& p, const LinkKey& key);
std::array<std::uint8_t, kPacketSize> encode(const StatePacket& p, const LinkKey& key);
/// Checks, in order: the size, the MAC (kAuth), the magic, the version and the CRC.
DecodeError decode(const std::uint8_t* data, std::size_t size, const LinkKey& key,
                   TargetPacket& out);
DecodeError decode(const std::uint8_t* data, std::size_t size, const LinkKey& key,
                   StatePacket& out);

/// Strictly growing 48-bit timestamps in 10 us units since 2015-01-01 UTC (MAVLink 2's), from the
/// wall clock: the next is max(wall clock, last + 1). Thread-safe.
class LinkClock {
 public:
  std::uint64_t next();

 private:
  std::atomic<std::uint64_t> last_{0};
};

/// Where a target may lie (physical units: m, rad), per dimension. Both ends of the link refuse a
/// target with a non-finite entry or one outside these bounds.
struct TargetLimits {
  std::array<double, 6> lower{-5, -5, -5, -6.3, -6.3, -6.3};
  std::array<double, 6> upper{5, 5, 5, 6.3, 6.3, 6.3};
  /// Throws std::invalid_argument unless every bound is finite and lower < upper.
  void validate() const;
  /// An empty string when `target` is finite and within the bounds, else what is wrong with it
  /// ("rx = nan is not a number", "x = 1e+300 is outside [-5, 5]").
  std::string check(const std::array<double, 6>& target) const;
};

/// The newest authenticated state report from the robot, as the sender received it.
struct RobotReport {
  StatePacket packet;
  std::int64_t received_ns = 0;  ///< sender's steady clock
};

/// Sends one datagram per call on a non-blocking UDP socket: send() returns at once whatever the
/// network does. Each call uses the next sequence number, sent or not, so the receiver sees
/// local drops as gaps. Each sender draws a non-zero session id of its own at construction, so a
/// receiver tells a restarted sender (sequence from 0 again) from a late datagram. A thread of
/// its own receives the robot's state reports on the same socket, checks them with the key and
/// keeps the newest: its challenge goes into every later datagram.
class RobotLinkSender {
 public:
  /// kSent: the datagram left. kRefused: it left, but the receiver's host reported nobody
  /// listening for an earlier one. kWouldBlock: the socket buffer is full, dropped here.
  /// kError: any other failure (status() names it). kInvalidTarget: the target was not finite or
  /// outside the limits: it was not sent; a hold datagram left in its place.
  enum class Result { kSent, kWouldBlock, kRefused, kError, kInvalidTarget };
  /// `host` is a numeric IPv4 address. Throws std::invalid_argument for a bad address, port 0 or
  /// bad limits, std::runtime_error if no socket can be made. `session` 0 draws a random one.
  RobotLinkSender(const std::string& host, std::uint16_t port, LinkKey key,
                  TargetLimits limits = {}, std::uint32_t session = 0, std::uint8_t link_id = 0);
  ~RobotLinkSender();
  RobotLinkSender(const RobotLinkSender&) = delete;
  RobotLinkSender& operator=(const RobotLinkSender&) = delete;

  Result send(const std::array<double, 6>& target, std::uint16_t flags = 0);
  /// Sends hold datagrams every 10 ms until the robot's first authenticated report (its
  /// challenge) arrives; false after `timeout_s` without one.
  bool wait_for_robot(double timeout_s);
  /// kOk while datagrams leave and the robot answers; kDisconnected when the receiver's host
  /// reports nobody listening (ICMP port unreachable); kConnecting or kFailed with the fix when
  /// the robot does not answer or its answers fail authentication (different key files).
  DeviceStatus status() const;
  /// The newest authenticated state report (none before the first).
  std::optional<RobotReport> report() const;
  std::uint64_t next_sequence() const { return sequence_.load(); }
  std::int64_t sent() const { return sent_.load(); }
  std::int64_t would_block() const { return would_block_.load(); }
  std::int64_t refused() const { return refused_.load(); }
  std::int64_t invalid() const { return invalid_.load(); }
  std::int64_t reports() const { return reports_.load(); }
  /// Reports refused: failed authentication, or a timestamp not newer than the last one.
  std::int64_t reports_refused() const { return reports_refused_.load(); }
  std::uint32_t session() const { return session_; }
  std::string destination() const { return destination_; }
  const LinkKey& key() const { return key_; }
  /// Start the sequence at `sequence` (tests of the wrap-around).
  void set_next_sequence(std::uint64_t sequence) { sequence_.store(sequence); }

 private:
  void receive_loop();
  void on_refused(std::int64_t now);

  int fd_ = -1;
  std::string destination_;
  LinkKey key_;
  TargetLimits limits_;
  std::uint32_t session_ = 0;
  std::uint8_t link_id_ = 0;
  LinkClock clock_;
  std::atomic<std::int64_t> invalid_{0};
  std::atomic<std::uint64_t> sequence_{0};
  std::atomic<std::int64_t> sent_{0}, would_block_{0}, refused_{0};
  std::atomic<std::int64_t> reports_{0}, reports_refused_{0};
  std::atomic<std::uint64_t> challenge_{0};
  std::atomic<bool> quit_{false};
  mutable std::mutex mutex_;
  DeviceStatus status_;
  std::int64_t first_send_ns_ = 0;
  std::int64_t last_refused_ns_ = 0;
  std::optional<RobotReport> report_;  // guarded by mutex_
  std::uint64_t last_report_timestamp_ = 0;
  std::thread receiver_;
};

/// The receiver's bookkeeping and its hold/stop rule, with time passed in (ns, steady clock) so
/// that it can be tested without waiting. Not thread-safe: one receiving thread owns it.
class ReceiverLogic {
 public:
  struct Rule {
    double hold_after_ms = 100.0;
    double stop_after_ms = 500.0;
    TargetLimits limits;
    /// Largest change of each dimension between consecutive targets (m, rad): from the last
    /// target taken (times the sequence numbers since it, up to 4, so that a lost datagram or
    /// three cost nothing), or from the measured pose when the robot stands (set_measured()).
    std::array<double, 6> max_step{0.1, 0.1, 0.1, 0.5, 0.5, 0.5};
    /// Largest forward jump of the sequence accepted within a session (datagrams); a farther one
    /// is refused as implausible ("jump") unless the robot has already stopped for silence.
    std::uint64_t max_jump = 1u << 16;
  };
  /// kInvalid: authentic, but its target is not finite, out of the limits or too far a step: the
  /// robot holds. kStale: from a session that a newer sender replaced. kJump: implausibly far
  /// ahead. kUnauthenticated: its MAC is not one made with the key. kUnproven: authentic, but it
  /// does not answer this run's challenge (recorded before the robot side started, or a sender
  /// that has not heard the robot yet). kReplay: its timestamp is not newer than the last one
  /// taken from its link id.
  enum class Verdict {
    kAccepted,
    kDuplicate,
    kLate,
    kBad,
    kInvalid,
    kStale,
    kJump,
    kUnauthenticated,
    kUnproven,
    kReplay
  };
  struct Counters {
    std::int64_t datagrams = 0;        ///< everything received
    std::int64_t accepted = 0;         ///< in order, newer than every earlier one
    std::int64_t missing = 0;          ///< sequence numbers skipped, less those that arrived late
    std::int64_t gaps = 0;             ///< times a jump forward was seen
    std::int64_t late = 0;             ///< arrived after a newer one (reordered); ignored
    std::int64_t duplicates = 0;       ///< a sequence number seen before; ignored
    std::int64_t bad = 0;              ///< wrong size, magic, version or CRC; ignored
    std::int64_t unauthenticated = 0;  ///< MAC not made with the key; ignored
    std::int64_t unproven = 0;         ///< not answering this run's challenge; ignored
    std::int64_t replayed = 0;         ///< timestamp not newer than the link's last; ignored
    std::int64_t invalid = 0;          ///< target not finite, out of the limits or too far a step
    std::int64_t stale = 0;            ///< from a replaced session; ignored
    std::int64_t jumps = 0;            ///< sequence implausibly far ahead; ignored
    std::int64_t sessions = 0;         ///< sender sessions followed (1 after the first datagram)
    std::int64_t holds = 0;            ///< transitions into kHolding
    std::int64_t stops = 0;            ///< transitions into kStopped (timeouts and end of stream)
    std::int64_t releases = 0;         ///< latched protective stops released
  };

  /// `key` checks every datagram; its challenge is drawn at random (non-zero) here, so that a
  /// datagram recorded before this receiver started is never followed.
  ReceiverLogic(Rule rule, LinkKey key);

  /// One datagram received at `now_ns`. `packet` receives the decoded packet (if it decoded),
  /// `skipped` the number of sequence numbers jumped over by an accepted packet, `error` the
  /// decode error of a bad or unauthenticated one.
  Verdict on_datagram(const std::uint8_t* data, std::size_t size, std::int64_t now_ns,
                      TargetPacket& packet, std::int64_t& skipped, DecodeError& error);
  /// Apply the timing rule at `now_ns`; returns the state after it.
  RobotState update(std::int64_t now_ns);
  /// Where the robot measures itself (physical units): the step limit's origin while it stands.
  void set_measured(const std::array<double, 6>& pose);

  RobotState state() const { return state_; }
  /// True while the robot has no target to hold: before the first target, and after a stop until
  /// the next target is taken. A hold then means standing where it is.
  bool standing() const { return standing_; }
  /// The target the robot tracks or holds (the last accepted one).
  const std::array<double, 6>& commanded() const { return commanded_; }
  /// Milliseconds since the last accepted packet at `now_ns` (-1 before the first).
  double age_ms(std::int64_t now_ns) const;
  const Counters& counters() const { return counters_; }
  const Rule& rule() const { return rule_; }
  const LinkKey& key() const { return key_; }
  std::uint32_t session() const { return session_; }
  std::uint64_t challenge() const { return challenge_; }
  /// Why the last datagram was refused as kInvalid (empty otherwise).
  const std::string& last_invalid() const { return last_invalid_; }

 private:
  Verdict check_session(const TargetPacket& packet);
  Verdict check_sequence(const TargetPacket& packet, std::int64_t now_ns, std::int64_t& skipped);
  Verdict take(const TargetPacket& packet, std::int64_t now_ns);
  std::string check_step(const TargetPacket& packet) const;

  Rule rule_;
  LinkKey key_;
  std::uint64_t challenge_ = 0;
  RobotState state_ = RobotState::kWaiting;
  bool have_last_ = false;
  bool ended_ = false;
  bool latched_ = false;       // a protective stop holds until an explicit release
  bool standing_ = true;       // no target to hold (see standing())
  bool invalid_hold_ = false;  // the newest datagram's target was refused: hold
  bool have_measured_ = false;
  std::array<double, 6> measured_{};
  std::uint32_t session_ = 0;
  std::array<std::uint32_t, 8> retired_{};  // sessions replaced by a newer sender
  std::size_t retired_next_ = 0;
  std::array<std::uint64_t, 256> last_timestamp_{};  // per link id
  std::string last_invalid_;
  std::uint64_t last_seq_ = 0;
  std::uint64_t commanded_seq_ = 0;  // the sequence of the target taken last
  std::uint64_t window_ = 0;         // bit i set: last_seq_ - i was received (i < 64)
  std::uint64_t span_ = 0;           // last_seq_ minus the first sequence of this stream
  std::int64_t last_accept_ns_ = 0;
  std::uint16_t last_flags_ = 0;
  std::array<double, 6> commanded_{};
  Counters counters_;
};

}  // namespace cubedagger::devices::link
