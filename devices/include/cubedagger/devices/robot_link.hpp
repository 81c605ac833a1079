#pragma once
// The robot link: the 6-D target pose streamed at the control rate over UDP, one self-contained
// datagram per control step (protocol in docs/devices.md, "Robot link"). The sender never blocks
// the control loop; the receiver side's rule is: hold the last target when commands stop for
// 100 ms, go to a safe stop at 500 ms.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>

#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices::link {

/// Datagram layout, version 2 (all fields little-endian, 80 bytes):
///   0  u32 magic "CDRL" (bytes 43 44 52 4C)   4 u16 version (2)   6 u16 flags
///   8  u64 sequence (starts at 0, +1 per packet, wraps)  16 i64 sender steady-clock stamp (ns)
///   24 6 x f64 target (x y z in m, rx ry rz in rad)  72 u32 session (non-zero, drawn per sender)
///   76 u32 CRC-32 (IEEE 802.3) of bytes 0..75
constexpr std::uint32_t kMagic = 0x4C524443u;
constexpr std::uint16_t kVersion = 2;
constexpr std::size_t kPacketSize = 80;

enum Flags : std::uint16_t {
  kFlagProtectiveStop = 1u << 0,  ///< stop now and stay stopped while the flag is set
  kFlagHold = 1u << 1,            ///< hold the current target (pause); the target field is ignored
  kFlagEndOfStream = 1u << 2,     ///< last packet of a session: safe stop, not a fault
};

struct TargetPacket {
  std::uint32_t session = 0;  ///< the sender's session id: a restarted sender draws a new one
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 6> target{};
  std::uint16_t flags = 0;
};

enum class DecodeError { kOk, kSize, kMagic, kVersion, kCrc };
const char* to_string(DecodeError e);

/// CRC-32 as in IEEE 802.3 (reflected polynomial 0xEDB88320, init and xor-out 0xFFFFFFFF), by zlib.
std::uint32_t crc32(const std::uint8_t* data, std::size_t size);
std::array<std::uint8_t, kPacketSize> encode(const TargetPacket& p);
DecodeError decode(const std::uint8_t* data, std::size_t size, TargetPacket& out);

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

/// Sends one datagram per call on a non-blocking UDP socket: send() returns at once whatever the
/// network does. Each call uses the next sequence number, sent or not, so the receiver sees
/// local drops as gaps. Each sender draws a non-zero session id of its own at construction, so a
/// receiver tells a restarted sender (sequence from 0 again) from a late datagram.
class RobotLinkSender {
 public:
  /// kSent: the datagram left. kRefused: it left, but the receiver's host reported nobody
  /// listening for an earlier one. kWouldBlock: the socket buffer is full, dropped here.
  /// kError: any other failure (status() names it). kInvalidTarget: the target was not finite or
  /// outside the limits: it was not sent; a hold datagram left in its place.
  enum class Result { kSent, kWouldBlock, kRefused, kError, kInvalidTarget };
  /// `host` is a numeric IPv4 address. Throws std::invalid_argument for a bad address, port 0 or
  /// bad limits, std::runtime_error if no socket can be made. `session` 0 draws a random one.
  RobotLinkSender(const std::string& host, std::uint16_t port, TargetLimits limits = {},
                  std::uint32_t session = 0);
  ~RobotLinkSender();
  RobotLinkSender(const RobotLinkSender&) = delete;
  RobotLinkSender& operator=(const RobotLinkSender&) = delete;

  Result send(const std::array<double, 6>& target, std::uint16_t flags = 0);
  /// kOk while datagrams leave; kDisconnected when the receiver's host reports nobody listening
  /// (ICMP port unreachable), with the address and the fix.
  DeviceStatus status() const;
  std::uint64_t next_sequence() const { return sequence_.load(); }
  std::int64_t sent() const { return sent_.load(); }
  std::int64_t would_block() const { return would_block_.load(); }
  std::int64_t refused() const { return refused_.load(); }
  std::int64_t invalid() const { return invalid_.load(); }
  std::uint32_t session() const { return session_; }
  std::string destination() const { return destination_; }
  /// Start the sequence at `sequence` (tests of the wrap-around).
  void set_next_sequence(std::uint64_t sequence) { sequence_.store(sequence); }

 private:
  int fd_ = -1;
  std::string destination_;
  TargetLimits limits_;
  std::uint32_t session_ = 0;
  std::atomic<std::int64_t> invalid_{0};
  std::atomic<std::uint64_t> sequence_{0};
  std::atomic<std::int64_t> sent_{0}, would_block_{0}, refused_{0};
  mutable std::mutex mutex_;
  DeviceStatus status_;
  std::int64_t last_refused_ns_ = 0;
};

/// What the robot does with the stream (the reference receiver's rule).
enum class RobotState {
  kWaiting,         ///< no command received yet: stand still
  kTracking,        ///< commands are fresh: track the newest target
  kHolding,         ///< no command for hold_after_ms: hold the last target
  kStopped,         ///< no command for stop_after_ms (or end of stream): safe stop
  kProtectiveStop,  ///< the sender demands a protective stop
};
const char* to_string(RobotState s);

/// The receiver's bookkeeping and its hold/stop rule, with time passed in (ns, steady clock) so
/// that it can be tested without waiting. Not thread-safe: one receiving thread owns it.
class ReceiverLogic {
 public:
  struct Rule {
    double hold_after_ms = 100.0;
    double stop_after_ms = 500.0;
    TargetLimits limits;
    /// Largest forward jump of the sequence accepted within a session (datagrams); a farther one
    /// is refused as implausible ("jump") unless the robot has already stopped for silence.
    std::uint64_t max_jump = 1u << 16;
  };
  /// kInvalid: decoded, but its target is not finite or out of the limits: the robot holds.
  /// kStale: from a session that an newer sender replaced. kJump: implausibly far ahead.
  enum class Verdict { kAccepted, kDuplicate, kLate, kBad, kInvalid, kStale, kJump };
  struct Counters {
    std::int64_t datagrams = 0;   ///< everything received
    std::int64_t accepted = 0;    ///< in order, newer than every earlier one
    std::int64_t missing = 0;     ///< sequence numbers skipped, less those that arrived late
    std::int64_t gaps = 0;        ///< times a jump forward was seen
    std::int64_t late = 0;        ///< arrived after a newer one (reordered); ignored
    std::int64_t duplicates = 0;  ///< a sequence number seen before; ignored
    std::int64_t bad = 0;         ///< wrong size, magic, version or CRC; ignored
    std::int64_t invalid = 0;     ///< target not finite or out of the limits; the robot holds
    std::int64_t stale = 0;       ///< from a replaced session; ignored
    std::int64_t jumps = 0;       ///< sequence implausibly far ahead; ignored
    std::int64_t sessions = 0;    ///< sender sessions seen (1 after the first datagram)
    std::int64_t holds = 0;       ///< transitions into kHolding
    std::int64_t stops = 0;       ///< transitions into kStopped (timeouts and end of stream)
  };

  ReceiverLogic() : ReceiverLogic(Rule{}) {}
  explicit ReceiverLogic(Rule rule);

  /// One datagram received at `now_ns`. `packet` receives the decoded packet (if it decoded),
  /// `skipped` the number of sequence numbers jumped over by an accepted packet, `error` the
  /// decode error of a bad one.
  Verdict on_datagram(const std::uint8_t* data, std::size_t size, std::int64_t now_ns,
                      TargetPacket& packet, std::int64_t& skipped, DecodeError& error);
  /// Apply the timing rule at `now_ns`; returns the state after it.
  RobotState update(std::int64_t now_ns);

  RobotState state() const { return state_; }
  /// The target the robot tracks or holds (the last accepted one).
  const std::array<double, 6>& commanded() const { return commanded_; }
  /// Milliseconds since the last accepted packet at `now_ns` (-1 before the first).
  double age_ms(std::int64_t now_ns) const;
  const Counters& counters() const { return counters_; }
  const Rule& rule() const { return rule_; }
  std::uint32_t session() const { return session_; }
  /// Why the last datagram was refused as kInvalid (empty otherwise).
  const std::string& last_invalid() const { return last_invalid_; }

 private:
  Rule rule_;
  RobotState state_ = RobotState::kWaiting;
  bool have_last_ = false;
  bool ended_ = false;
  bool invalid_hold_ = false;  // the newest datagram's target was refused: hold
  std::uint32_t session_ = 0;
  std::array<std::uint32_t, 8> retired_{};  // sessions replaced by a newer sender
  std::size_t retired_next_ = 0;
  std::string last_invalid_;
  std::uint64_t last_seq_ = 0;
  std::uint64_t window_ = 0;  // bit i set: last_seq_ - i was received (i < 64)
  std::uint64_t span_ = 0;    // last_seq_ minus the first sequence of this stream
  std::int64_t last_accept_ns_ = 0;
  std::uint16_t last_flags_ = 0;
  std::array<double, 6> commanded_{};
  Counters counters_;
};

}  // namespace cubedagger::devices::link
