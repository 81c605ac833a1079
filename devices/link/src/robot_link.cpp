// Robot link: packet coding, the non-blocking sender and the receiver's rule.

#include "cubedagger/devices/robot_link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <zlib.h>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>

namespace cubedagger::devices::link {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

constexpr const char* kDimNames[6] = {"x", "y", "z", "rx", "ry", "rz"};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::uint32_t draw_session() {
  std::random_device rd;
  std::uint32_t s = 0;
  while (s == 0) s = static_cast<std::uint32_t>(rd()) ^ static_cast<std::uint32_t>(now_ns());
  return s;
}

}  // namespace

const char* to_string(DecodeError e) {
  switch (e) {
    case DecodeError::kOk:
      return "ok";
    case DecodeError::kSize:
      return "size";
    case DecodeError::kMagic:
      return "magic";
    case DecodeError::kVersion:
      return "version";
    case DecodeError::kCrc:
      return "crc";
  }
  return "unknown";
}

const char* to_string(RobotState s) {
  switch (s) {
    case RobotState::kWaiting:
      return "waiting";
    case RobotState::kTracking:
      return "tracking";
    case RobotState::kHolding:
      return "holding";
    case RobotState::kStopped:
      return "stopped";
    case RobotState::kProtectiveStop:
      return "protective-stop";
  }
  return "unknown";
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  return std::uint32_t(::crc32_z(0, data, size));
}

std::array<std::uint8_t, kPacketSize> encode(const TargetPacket& p) {
  std::array<std::uint8_t, kPacketSize> b{};
  put_u32(&b[0], kMagic);
  put_u16(&b[4], kVersion);
  put_u16(&b[6], p.flags);
  put_u64(&b[8], p.sequence);
  put_u64(&b[16], static_cast<std::uint64_t>(p.stamp_ns));
  for (int i = 0; i < 6; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, &p.target[i], 8);
    put_u64(&b[24 + 8 * i], bits);
  }
  put_u32(&b[72], p.session);
  put_u32(&b[76], crc32(b.data(), 76));
  return b;
}

DecodeError decode(const std::uint8_t* data, std::size_t size, TargetPacket& out) {
  if (size != kPacketSize) return DecodeError::kSize;
  if (get_u32(data) != kMagic) return DecodeError::kMagic;
  if (get_u16(data + 4) != kVersion) return DecodeError::kVersion;
  if (get_u32(data + 76) != crc32(data, 76)) return DecodeError::kCrc;
  out.flags = get_u16(data + 6);
  out.session = get_u32(data + 72);
  out.sequence = get_u64(data + 8);
  out.stamp_ns = static_cast<std::int64_t>(get_u64(data + 16));
  for (int i = 0; i < 6; ++i) {
    const std::uint64_t bits = get_u64(data + 24 + 8 * i);
    std::memcpy(&out.target[i], &bits, 8);
  }
  return DecodeError::kOk;
}

void TargetLimits::validate() const {
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || !(lower[i] < upper[i]))
      throw std::invalid_argument(std::string("robot link: the limits of ") + kDimNames[i] +
                                  " must be finite with lower < upper (got [" + number(lower[i]) +
                                  ", " + number(upper[i]) + "])");
  }
}

std::string TargetLimits::check(const std::array<double, 6>& target) const {
  for (int i = 0; i < 6; ++i) {
    const double v = target[i];
    if (!std::isfinite(v)) return std::string(kDimNames[i]) + " = " + number(v) + " is not finite";
    if (v < lower[i] || v > upper[i])
      return std::string(kDimNames[i]) + " = " + number(v) + " is outside [" + number(lower[i]) +
             ", " + number(upper[i]) + "]";
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Sender

RobotLinkSender::RobotLinkSender(const std::string& host, std::uint16_t port, TargetLimits limits,
                                 std::uint32_t session)
    : limits_(limits), session_(session != 0 ? session : draw_session()) {
  limits_.validate();
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  if (port == 0)
    throw std::invalid_argument(
        "robot link: port 0 is not a destination: give the receiver's "
        "UDP port (e.g. --port 30002)");
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1)
    throw std::invalid_argument("robot link: '" + host +
                                "' is not a numeric IPv4 address (e.g. 127.0.0.1 or 192.168.1.10)");
  destination_ = host + ":" + std::to_string(port);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0)
    throw std::runtime_error(std::string("robot link: cannot create a UDP socket: ") +
                             std::strerror(errno));
  // connect() fixes the destination and lets the kernel report "port unreachable" as
  // ECONNREFUSED on a later send.
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error("robot link: cannot address " + destination_ + ": " + err);
  }
  status_ = {Health::kConnecting, "sending to robot at " + destination_ + " (nothing sent yet)"};
}

RobotLinkSender::~RobotLinkSender() {
  if (fd_ >= 0) ::close(fd_);
}

RobotLinkSender::Result RobotLinkSender::send(const std::array<double, 6>& target,
                                              std::uint16_t flags) {
  TargetPacket p;
  p.session = session_;
  p.sequence = sequence_.fetch_add(1);
  p.stamp_ns = now_ns();
  p.target = target;
  p.flags = flags;
  // A target the robot must not take never leaves: a hold goes out in its place, so the robot
  // keeps still at once instead of waiting for the silence rule.
  std::string invalid;
  if (!(flags & (kFlagHold | kFlagProtectiveStop))) invalid = limits_.check(target);
  if (!invalid.empty()) {
    ++invalid_;
    p.target = {};
    p.flags = static_cast<std::uint16_t>(flags | kFlagHold);
  }
  const auto bytes = encode(p);
  const Result ok = invalid.empty() ? Result::kSent : Result::kInvalidTarget;
  if (!invalid.empty()) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = {Health::kFailed, "refused to send the target to " + destination_ + ": " + invalid +
                                    " (the robot was told to hold; the sender's source is faulty)"};
  }
  // A pending ICMP "port unreachable" from an earlier datagram is reported (and cleared) by the
  // next send: count it, then try once more so this datagram still leaves.
  bool refused = false;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(bytes.size())) {
      ++sent_;
      std::lock_guard<std::mutex> lock(mutex_);
      // Healthy again only once no refusal was reported for a second.
      if (ok == Result::kSent && !refused && status_.health != Health::kOk &&
          (last_refused_ns_ == 0 || p.stamp_ns - last_refused_ns_ > 1'000'000'000))
        status_ = {Health::kOk, "streaming targets to robot at " + destination_};
      if (ok != Result::kSent) return ok;
      return refused ? Result::kRefused : Result::kSent;
    }
    if (n < 0 && errno == ECONNREFUSED && !refused) {
      refused = true;
      ++refused_;
      std::lock_guard<std::mutex> lock(mutex_);
      last_refused_ns_ = p.stamp_ns;
      status_ = {Health::kDisconnected, "nobody listens at " + destination_ +
                                            " (port unreachable): start the robot's receiver (e.g. "
                                            "'cubedagger-robot-receiver --port " +
                                            destination_.substr(destination_.rfind(':') + 1) +
                                            " --log robot.log') or fix the address"};
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      ++would_block_;
      return Result::kWouldBlock;  // dropped locally; the receiver sees a gap
    }
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = {Health::kDisconnected,
               "cannot send to robot at " + destination_ + ": " + std::strerror(errno)};
    return Result::kError;
  }
  return Result::kRefused;
}

DeviceStatus RobotLinkSender::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

// ---------------------------------------------------------------------------------------------
// Receiver rule

ReceiverLogic::ReceiverLogic(Rule rule) : rule_(rule) {
  rule_.limits.validate();
  if (rule_.max_jump < 64)
    throw std::invalid_argument("robot receiver: max_jump must be at least 64 datagrams");
  if (!(rule_.hold_after_ms > 0) || !(rule_.stop_after_ms > rule_.hold_after_ms))
    throw std::invalid_argument("robot receiver: need 0 < hold_after_ms < stop_after_ms (got " +
                                std::to_string(rule_.hold_after_ms) + " and " +
                                std::to_string(rule_.stop_after_ms) + ")");
}

double ReceiverLogic::age_ms(std::int64_t now_ns) const {
  if (!have_last_) return -1.0;
  return (now_ns - last_accept_ns_) * 1e-6;
}

ReceiverLogic::Verdict ReceiverLogic::on_datagram(const std::uint8_t* data, std::size_t size,
                                                  std::int64_t now_ns, TargetPacket& packet,
                                                  std::int64_t& skipped, DecodeError& error) {
  ++counters_.datagrams;
  skipped = 0;
  error = decode(data, size, packet);
  if (error != DecodeError::kOk) {
    ++counters_.bad;
    return Verdict::kBad;
  }
  // A datagram from a session that a newer sender replaced is old news.
  for (std::uint32_t r : retired_) {
    if (r != 0 && r == packet.session) {
      ++counters_.stale;
      return Verdict::kStale;
    }
  }
  if (!have_last_ || packet.session != session_) {
    // The first datagram, or a restarted sender: its stream starts here.
    if (have_last_) {
      retired_[retired_next_] = session_;
      retired_next_ = (retired_next_ + 1) % retired_.size();
    }
    session_ = packet.session;
    ++counters_.sessions;
    have_last_ = false;
  }
  const std::uint64_t seq = packet.sequence;
  // Sequence numbers compare modulo 2^64 (serial-number arithmetic): the successor of 2^64-1 is
  // 0, and a datagram "ahead" by more than half the range is behind.
  const auto ahead = static_cast<std::int64_t>(seq - last_seq_);
  if (have_last_ && ahead <= 0) {
    const std::uint64_t back = static_cast<std::uint64_t>(-ahead);
    if (back < 64 && (window_ >> back) & 1u) {
      ++counters_.duplicates;
      return Verdict::kDuplicate;
    }
    if (back < 64 && back <= span_) {  // not before the stream's first datagram
      window_ |= std::uint64_t{1} << back;
      --counters_.missing;  // it was counted missing when the gap opened
    }
    ++counters_.late;
    return Verdict::kLate;
  }
  // A jump farther than any plausible loss is refused, unless the robot already stopped for
  // silence (then the stream starts over wherever it now is).
  const bool resync = have_last_ && age_ms(now_ns) >= rule_.stop_after_ms;
  const bool far = have_last_ && static_cast<std::uint64_t>(ahead) > rule_.max_jump;
  if (far && !resync) {
    ++counters_.jumps;
    return Verdict::kJump;
  }
  if (have_last_ && !far) {
    const std::uint64_t jump = static_cast<std::uint64_t>(ahead);
    if (jump > 1) {
      skipped = static_cast<std::int64_t>(jump - 1);
      counters_.missing += skipped;
      ++counters_.gaps;
    }
    window_ = jump >= 64 ? 1u : (window_ << jump) | 1u;
    span_ = span_ + jump < span_ ? ~std::uint64_t{0} : span_ + jump;
  } else {
    window_ = 1u;
    span_ = 0;
  }
  have_last_ = true;
  last_seq_ = seq;
  last_accept_ns_ = now_ns;
  last_flags_ = packet.flags;
  ended_ = (packet.flags & kFlagEndOfStream) != 0;
  const bool takes_target = !(packet.flags & (kFlagHold | kFlagProtectiveStop));
  last_invalid_ = takes_target ? rule_.limits.check(packet.target) : std::string();
  invalid_hold_ = !last_invalid_.empty();
  if (invalid_hold_) {
    // A broken sender: keep the last good target and hold it now.
    ++counters_.invalid;
    update(now_ns);
    return Verdict::kInvalid;
  }
  ++counters_.accepted;
  if (takes_target) commanded_ = packet.target;
  update(now_ns);
  return Verdict::kAccepted;
}

RobotState ReceiverLogic::update(std::int64_t now_ns) {
  RobotState next = state_;
  if (!have_last_) {
    next = RobotState::kWaiting;
  } else if (last_flags_ & kFlagProtectiveStop) {
    next = RobotState::kProtectiveStop;
  } else if (ended_) {
    next = RobotState::kStopped;
  } else {
    const double age = age_ms(now_ns);
    if (age >= rule_.stop_after_ms)
      next = RobotState::kStopped;
    else if (age >= rule_.hold_after_ms || (last_flags_ & kFlagHold) || invalid_hold_)
      next = RobotState::kHolding;
    else
      next = RobotState::kTracking;
  }
  if (next != state_) {
    if (next == RobotState::kHolding) ++counters_.holds;
    if (next == RobotState::kStopped) ++counters_.stops;
    state_ = next;
  }
  return state_;
}

}  // namespace cubedagger::devices::link
