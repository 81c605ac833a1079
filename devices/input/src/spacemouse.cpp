// SpaceMouse through libspnav 1.0 and spacenavd.
//
// libspnav facts this file is built around (checked against the installed library):
// - spnav_poll_event() returns 0 both when nothing is pending and when the daemon has closed the
//   socket, so end-of-file is detected with poll() + recv(MSG_PEEK) == 0 on spnav_fd().
// - every request (evmask, device queries) first discards whatever is pending on the socket,
//   events included, so libspnav's requests are made only while connecting; the liveness check
//   while teaching is written on the socket here, and its reply read with the events.
// - spnav_poll_event() reads 32 bytes with one read(): stray bytes that are not a multiple of 32
//   shift every later event. The reader frames the records itself.
// - an unplugged device sends no zero motion: the device-remove event zeroes the axes here.
// - a device held still sends nothing: the latest value is kept for as long as it is valid.
// - spnav_open() leaks a small allocation on every failed connection, so the reader first checks
//   the socket with a connection of its own and calls spnav_open() only when that succeeds.

#include <poll.h>
#include <pthread.h>
#include <spnav.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>

#include "cubedagger/devices/spacemouse.hpp"

namespace cubedagger::devices {
namespace {

constexpr const char* kDefaultSocket = "/var/run/spnav.sock";
// spacenavd protocol v1 (src/proto.h): requests and replies are 8 x int32 tagged 0x7faa0000.
constexpr std::int32_t kReqTag = 0x7faa0000;
constexpr std::int32_t kReqGetSens = kReqTag | 0x1002;
constexpr int kRecord = 32;
// Event types of protocol v1 (UEV_MOTION .. UEV_RAWBUTTON).
constexpr std::int32_t kUevMotion = 0, kUevPress = 1, kUevRelease = 2, kUevDev = 3, kUevLast = 6;
// Largest raw count taken as real: devices report about +-350 (spacenavd may scale them).
constexpr std::int32_t kMaxRaw = 1 << 15;
constexpr const char* kStartHint =
    "start it with 'sudo systemctl start spacenavd' (Debian package spacenavd)";

// libspnav holds one connection in global variables: one SpaceMouse per process at a time.
std::atomic<bool> g_library_in_use{false};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string retry_text(int retry_ms) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "retrying every %.1f s", retry_ms / 1000.0);
  return buf;
}

// Connect to `path` with a socket of our own; returns 0 or the errno of the failure.
int probe_socket(const std::string& path) {
  const int s = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (s < 0) return errno;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  const int rc = ::connect(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  const int err = rc == 0 ? 0 : errno;
  ::close(s);
  return err;
}

std::string probe_failure_message(const std::string& path, int err, int retry_ms) {
  switch (err) {
    case ENOENT:
      return "spacenavd is not running (no socket at " + path + "): " + kStartHint + "; " +
             retry_text(retry_ms);
    case ECONNREFUSED:
      return "spacenavd is not running (" + path +
             " exists but nobody listens; the daemon probably crashed): restart it with "
             "'sudo systemctl restart spacenavd'; " +
             retry_text(retry_ms);
    case EACCES:
    case EPERM:
      return "permission denied on spacenavd's socket " + path +
             ": run the application as a user who may use it (check the socket's owner and "
             "mode); " +
             retry_text(retry_ms);
    default:
      return "cannot connect to spacenavd at " + path + ": " + std::strerror(err) + "; " +
             retry_text(retry_ms);
  }
}

}  // namespace

std::vector<std::string> spacenavd_socket_paths() {
  std::vector<std::string> paths;
  if (const char* env = std::getenv("SPNAV_SOCKET"); env && *env) paths.emplace_back(env);
  std::ifstream rc("/etc/spnavrc");
  std::string line;
  while (rc && std::getline(rc, line)) {
    const std::string l = trim(line);
    if (l.empty() || l[0] == '#') continue;
    if (l.compare(0, 6, "socket") == 0) {
      const auto eq = l.find('=');
      if (eq == std::string::npos) continue;
      const std::string p = trim(l.substr(eq + 1));
      if (!p.empty()) paths.push_back(p);
      break;
    }
  }
  paths.emplace_back(kDefaultSocket);
  return paths;
}

SpaceMouse::SpaceMouse(SpaceMouseConfig config) : SpaceMouse(std::move(config), Options{}) {}

SpaceMouse::SpaceMouse(SpaceMouseConfig config, Options options)
    : options_(std::move(options)), config_(config) {
  config_.validate();
  status_ = {Health::kConnecting, "SpaceMouse not started"};
  InputState s;
  s.deadman_ok = config_.deadman_button < 0;
  mailbox_.publish(s);
}

SpaceMouse::~SpaceMouse() { stop(); }

std::string SpaceMouse::name() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_name_.empty() ? "SpaceMouse" : "SpaceMouse (" + device_name_ + ")";
}

void SpaceMouse::start() {
  if (thread_.joinable()) return;
  if (g_library_in_use.exchange(true)) {
    set_status(Health::kFailed,
               "another SpaceMouse is already open in this process (libspnav allows one "
               "connection per process): use that instance or stop it first");
    return;
  }
  owns_library_ = true;
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    g_library_in_use = false;
    owns_library_ = false;
    set_status(Health::kFailed,
               std::string("cannot create the SpaceMouse wake-up event: ") + std::strerror(errno));
    return;
  }
  stop_ = false;
  set_status(Health::kConnecting, "connecting to spacenavd");
  thread_ = std::thread([this] { run(); });
}

void SpaceMouse::stop() {
  if (thread_.joinable()) {
    stop_ = true;
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  if (wake_fd_ >= 0) {
    ::close(wake_fd_);
    wake_fd_ = -1;
  }
  if (owns_library_) {
    owns_library_ = false;
    g_library_in_use = false;
    std::lock_guard<std::mutex> lock(mutex_);
    connected_ = false;
    raw_ = {};
    buttons_ = 0;
    publish_locked();
    status_ = {Health::kDisconnected, "SpaceMouse stopped by the application"};
  }
}

InputState SpaceMouse::latest() const { return mailbox_.latest(); }

DeviceStatus SpaceMouse::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void SpaceMouse::set_config(const SpaceMouseConfig& config) {
  config.validate();
  std::lock_guard<std::mutex> lock(mutex_);
  config_ = config;
  publish_locked();
}

SpaceMouseConfig SpaceMouse::config() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return config_;
}

std::array<int, 6> SpaceMouse::raw_axes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return raw_;
}

void SpaceMouse::set_status(Health health, const std::string& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = {health, message};
}

void SpaceMouse::publish_locked() {
  InputState s;
  s.buttons = buttons_;
  s.connected = connected_;
  s.deadman_ok = config_.deadman_button < 0 || (buttons_ >> config_.deadman_button) & 1u;
  if (connected_ && s.deadman_ok) s.axes = shape_spacemouse_axes(config_, raw_);
  s.stamp_ns = stamp_ns_;
  s.events = events_;
  mailbox_.publish(s);
}

bool SpaceMouse::try_connect() {
  ++attempts_;
  // Check the sockets libspnav will try, in its order, with a connection of our own.
  const auto paths = spacenavd_socket_paths();
  int err = 0;
  std::string path;
  for (const auto& p : paths) {
    path = p;
    err = probe_socket(p);
    if (err == 0) break;
  }
  if (err != 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    const Health h = connections_ > 0 ? Health::kDisconnected : Health::kConnecting;
    status_ = {h, probe_failure_message(path, err, options_.retry_ms)};
    return false;
  }
  if (spnav_open() == -1) {
    set_status(connections_ > 0 ? Health::kDisconnected : Health::kConnecting,
               "spacenavd at " + path + " refused the connection (" + std::strerror(errno) +
                   "): restart it with 'sudo systemctl restart spacenavd'; " +
                   retry_text(options_.retry_ms));
    return false;
  }
  daemon_connected_ = true;
  const int proto = spnav_protocol();
  if (proto < 1) {
    // No answer to the protocol handshake: a hung daemon, or one older than 0.8. Neither can be
    // watched for life nor reports unplugging, so neither may teach.
    spnav_close();
    daemon_connected_ = false;
    set_status(Health::kFailed,
               "spacenavd at " + path +
                   " accepted the connection but did not answer the protocol handshake: it is "
                   "hung, or older than 0.8 (which cannot report an unplugged device): restart it "
                   "with 'sudo systemctl restart spacenavd', or upgrade it; " +
                   retry_text(options_.retry_ms));
    return false;
  }
  bool device_present = true;
  std::string dev_name;
  {
    // The only requests of the session: every request discards pending events.
    spnav_client_name("CubeDAgger Studio");
    spnav_evmask(SPNAV_EVMASK_MOTION | SPNAV_EVMASK_BUTTON | SPNAV_EVMASK_DEV);
    const int type = spnav_dev_type();
    daemon_requests_ += 3;
    device_present = type >= 0;
    if (device_present) {
      char buf[128] = {0};
      ++daemon_requests_;
      if (spnav_dev_name(buf, sizeof buf) >= 0) dev_name = buf;
    }
  }
  ++connections_;
  rx_.clear();
  misaligned_since_ = 0;
  heartbeat_pending_since_ = 0;
  next_heartbeat_ns_ = now_ns() + std::int64_t(options_.heartbeat_ms) * 1000000;
  std::lock_guard<std::mutex> lock(mutex_);
  device_name_ = dev_name;
  raw_ = {};
  buttons_ = 0;
  connected_ = device_present;
  stamp_ns_ = now_ns();
  publish_locked();
  if (device_present) {
    status_ = {Health::kOk, "SpaceMouse" + (dev_name.empty() ? "" : " '" + dev_name + "'") +
                                " connected via spacenavd at " + path};
  } else {
    status_ = {Health::kConnecting,
               "spacenavd is running but no 6-DoF device is plugged in: plug in the SpaceMouse "
               "(spacenavd picks it up by itself); axes are zero until then"};
  }
  return true;
}

void SpaceMouse::disconnect(Health health, const std::string& message) {
  if (daemon_connected_) spnav_close();
  daemon_connected_ = false;
  std::lock_guard<std::mutex> lock(mutex_);
  connected_ = false;
  raw_ = {};
  buttons_ = 0;
  stamp_ns_ = now_ns();
  publish_locked();
  status_ = {health, message};
}

// Whether a record can be what spacenavd sends: an event of protocol v1 with plausible values,
// or a reply to a request.
static bool record_is_valid(const std::int32_t* w) {
  if ((w[0] & 0xffff0000) == kReqTag) return true;  // a reply
  if (w[0] < 0 || w[0] > kUevLast) return false;
  if (w[0] == kUevMotion) {
    for (int i = 1; i <= 6; ++i)
      if (w[i] > kMaxRaw || w[i] < -kMaxRaw) return false;
    return w[7] >= 0;
  }
  if (w[0] == kUevPress || w[0] == kUevRelease) return w[1] >= 0 && w[1] < 1024;
  if (w[0] == kUevDev) return w[1] == 0 || w[1] == 1;
  return true;  // configuration and raw events are not used
}

bool SpaceMouse::decode_records() {
  // All or nothing: one invalid record means the stream cannot be trusted, so none of the batch
  // reaches the axes.
  const std::size_t n = rx_.size() / kRecord;
  std::vector<std::int32_t> w(n * 8);
  std::memcpy(w.data(), rx_.data(), n * kRecord);
  for (std::size_t r = 0; r < n; ++r)
    if (!record_is_valid(&w[r * 8])) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  bool changed = false;
  for (std::size_t r = 0; r < n; ++r) {
    const std::int32_t* e = &w[r * 8];
    if ((e[0] & 0xffff0000) == kReqTag) {
      if (e[0] == kReqGetSens) {
        heartbeat_pending_since_ = 0;
        ++heartbeats_answered_;
      }
      continue;
    }
    switch (e[0]) {
      case kUevMotion:
        raw_ = {e[1], e[2], e[3], e[4], e[5], e[6]};
        if (!connected_) {
          // Motion proves a device is there (a device-add event may have been discarded by a
          // request while connecting).
          connected_ = true;
          status_ = {Health::kOk, "SpaceMouse connected via spacenavd"};
        }
        break;
      case kUevPress:
      case kUevRelease:
        if (e[1] < 32) {
          const std::uint32_t bit = 1u << e[1];
          buttons_ = e[0] == kUevPress ? (buttons_ | bit) : (buttons_ & ~bit);
        }
        break;
      case kUevDev:
        if (e[1] == 1) {
          connected_ = false;
          raw_ = {};
          buttons_ = 0;
          status_ = {Health::kDisconnected,
                     "the SpaceMouse was unplugged (spacenavd reported its removal): plug it "
                     "back in; axes are zero until then"};
        } else {
          connected_ = true;
          char usb[64];
          std::snprintf(usb, sizeof usb, " (USB %04x:%04x)", e[4] & 0xffff, e[5] & 0xffff);
          status_ = {Health::kOk, std::string("SpaceMouse plugged in") + usb};
        }
        break;
      default:
        continue;
    }
    ++events_;
    changed = true;
  }
  if (changed) {
    stamp_ns_ = now_ns();
    publish_locked();
  }
  return true;
}

void SpaceMouse::read_socket(std::int64_t now) {
  const int fd = spnav_fd();
  for (;;) {
    std::uint8_t buf[4096];
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      rx_.insert(rx_.end(), buf, buf + n);
      continue;
    }
    if (n == 0) {
      disconnect(Health::kDisconnected,
                 std::string("spacenavd stopped (it closed the connection): ") + kStartHint +
                     "; reconnecting by itself, " + retry_text(options_.retry_ms));
      return;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) break;
    disconnect(Health::kDisconnected, std::string("lost the connection to spacenavd (") +
                                          std::strerror(errno) + "): " + kStartHint +
                                          "; reconnecting by itself");
    return;
  }
  if (rx_.size() % kRecord != 0) {
    // A partial record: wait a little for the rest (misaligned_ms), decode nothing meanwhile.
    if (misaligned_since_ == 0) misaligned_since_ = now;
    return;
  }
  misaligned_since_ = 0;
  if (!decode_records()) {
    disconnect(Health::kDisconnected,
               "spacenavd sent a record that is no event (malformed data): reconnecting to "
               "resynchronise; axes are zero until then");
    ++resyncs_;  // counted once the status says so, so that a watcher never sees the old one
    return;
  }
  rx_.clear();
}

void SpaceMouse::heartbeat(std::int64_t now) {
  if (heartbeat_pending_since_ != 0 &&
      now - heartbeat_pending_since_ > std::int64_t(options_.silence_ms) * 1000000) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "spacenavd stopped answering (no reply to a liveness check in %.1f s): it is "
                  "hung; restart it with 'sudo systemctl restart spacenavd'; ",
                  options_.silence_ms / 1000.0);
    disconnect(Health::kFailed, buf + retry_text(options_.retry_ms));
    return;
  }
  if (now < next_heartbeat_ns_) return;
  next_heartbeat_ns_ = now + std::int64_t(options_.heartbeat_ms) * 1000000;
  if (heartbeat_pending_since_ != 0) return;  // still waiting for the last one
  std::int32_t req[8] = {kReqGetSens, 0, 0, 0, 0, 0, 0, 0};
  const ssize_t n = ::send(spnav_fd(), req, sizeof req, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof req)) {
    heartbeat_pending_since_ = now;
    ++heartbeats_sent_;
  } else if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
    disconnect(Health::kDisconnected, std::string("lost the connection to spacenavd (") +
                                          std::strerror(errno) + "): " + kStartHint +
                                          "; reconnecting by itself");
  } else {
    heartbeat_pending_since_ = now;  // the socket is full: the daemon is not reading either
  }
}

void SpaceMouse::run() {
  // A request written to a daemon that just died must not kill the process with SIGPIPE; the
  // signal stays blocked (and pending, harmlessly) on this thread only.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  while (!stop_) {
    if (!daemon_connected_ && !try_connect()) {
      pollfd w{wake_fd_, POLLIN, 0};
      ::poll(&w, 1, options_.retry_ms);
      continue;
    }
    pollfd fds[2] = {{spnav_fd(), POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    const int wait_ms = std::min({options_.poll_ms, options_.heartbeat_ms,
                                  misaligned_since_ != 0 ? options_.misaligned_ms : 1 << 30});
    const int r = ::poll(fds, 2, std::max(1, wait_ms));
    if (stop_) break;
    std::int64_t now = now_ns();
    if (r > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR))) {
      if (options_.before_drain) options_.before_drain();
      read_socket(now);
      if (!daemon_connected_) continue;
    }
    now = now_ns();
    if (misaligned_since_ != 0 &&
        now - misaligned_since_ > std::int64_t(options_.misaligned_ms) * 1000000) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "spacenavd sent %zu stray bytes (not a whole 32-byte record): reconnecting "
                    "to resynchronise; axes are zero until then",
                    rx_.size() % kRecord);
      disconnect(Health::kDisconnected, buf);
      ++resyncs_;
      continue;
    }
    heartbeat(now);
  }
  if (daemon_connected_) spnav_close();
  daemon_connected_ = false;
}

}  // namespace cubedagger::devices
