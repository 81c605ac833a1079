// FakeSpacenavd: spacenavd's UNIX-socket protocol v1, enough for libspnav 1.0 clients.

#include "fake_spacenavd.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace cubedagger::devices::testing {
namespace {

constexpr std::int32_t kReqTag = 0x7faa0000;
constexpr std::int32_t kHandshake = kReqTag | 0x5500 | 1;
constexpr std::int32_t kUevMotion = 0, kUevPress = 1, kUevRelease = 2, kUevDev = 3;
constexpr std::int32_t kDevTypeSpaceNavigator = 0x206;

void write_all(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::send(fd, p, size, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the client went away
    p += n;
    size -= static_cast<std::size_t>(n);
  }
}

}  // namespace

FakeSpacenavd::FakeSpacenavd(std::string socket_path, Options options)
    : path_(std::move(socket_path)), options_(std::move(options)) {}

FakeSpacenavd::~FakeSpacenavd() { kill(true); }

void FakeSpacenavd::start() {
  if (thread_.joinable()) return;
  ::unlink(path_.c_str());
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
  if (listen_fd_ < 0 || ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listen_fd_, 8) != 0) {
    const std::string err = std::strerror(errno);
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
    throw std::runtime_error("fake spacenavd cannot listen on " + path_ + ": " + err);
  }
  if (::pipe2(wake_, O_CLOEXEC) != 0) throw std::runtime_error("fake spacenavd: pipe failed");
  thread_ = std::thread([this] { serve(); });
}

void FakeSpacenavd::kill(bool remove_socket) {
  if (!thread_.joinable()) return;
  const char c = 'q';
  [[maybe_unused]] const ssize_t n = ::write(wake_[1], &c, 1);
  thread_.join();
  ::close(wake_[0]);
  ::close(wake_[1]);
  wake_[0] = wake_[1] = -1;
  // A dying daemon stops listening no later than it drops its clients: a client that sees its
  // connection close and reconnects at once must find nothing listening.
  ::close(listen_fd_);
  listen_fd_ = -1;
  if (remove_socket) ::unlink(path_.c_str());
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& cl : clients_) ::close(cl.fd);
  clients_.clear();
}

int FakeSpacenavd::clients() const {
  std::lock_guard<std::mutex> lock(mutex_);
  int n = 0;
  for (const auto& c : clients_) n += c.handshaken ? 1 : 0;
  return n;
}

void FakeSpacenavd::set_has_device(bool v) {
  std::lock_guard<std::mutex> lock(mutex_);
  options_.has_device = v;
}

void FakeSpacenavd::serve() {
  for (;;) {
    std::vector<pollfd> fds;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      fds.push_back({wake_[0], POLLIN, 0});
      fds.push_back({listen_fd_, POLLIN, 0});
      for (const auto& c : clients_) fds.push_back({c.fd, POLLIN, 0});
    }
    if (::poll(fds.data(), fds.size(), 1000) < 0 && errno != EINTR) return;
    if (fds[0].revents) return;
    if (fds[1].revents & POLLIN) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        ++accepted_;
        std::lock_guard<std::mutex> lock(mutex_);
        clients_.push_back(Client{fd, false, false, {}});
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 2; i < fds.size(); ++i) {
      if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      for (auto it = clients_.begin(); it != clients_.end(); ++it) {
        if (it->fd != fds[i].fd) continue;
        char buf[512];
        const ssize_t n = ::recv(it->fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
          ::close(it->fd);
          clients_.erase(it);
        } else if (n > 0) {
          it->buf.insert(it->buf.end(), buf, buf + n);
          handle(*it);
        }
        break;
      }
    }
  }
}

void FakeSpacenavd::handle(Client& c) {
  if (silent_) {
    c.buf.clear();  // hung: reads, never answers
    return;
  }
  if (!c.handshaken) {
    if (c.buf.size() < 4) return;
    std::int32_t word;
    std::memcpy(&word, c.buf.data(), 4);
    c.buf.erase(c.buf.begin(), c.buf.begin() + 4);
    c.handshaken = true;
    if (options_.protocol >= 1 && word == kHandshake) {
      write_all(c.fd, &word, 4);
    } else {
      c.v0 = true;  // this client speaks protocol v0
    }
  }
  if (options_.protocol == 0 || c.v0) {
    c.buf.clear();  // protocol v0 clients only send 4-byte sensitivity floats
    return;
  }
  while (c.buf.size() >= 32) {
    std::int32_t rr[8];
    std::memcpy(rr, c.buf.data(), 32);
    c.buf.erase(c.buf.begin(), c.buf.begin() + 32);
    const std::int32_t type = rr[0];
    const int code = type & 0xffff;
    if (code == 0x1002) {  // REQ_GET_SENS: the client's liveness check
      ++heartbeats_;
      float one = 1.0f;
      std::int32_t bits;
      std::memcpy(&bits, &one, 4);
      reply(c, type, {bits}, 0);
      continue;
    }
    ++total_requests_;
    switch (code) {
      case 0x1000:  // REQ_SET_NAME: string chunks, no reply
        break;
      case 0x1003:  // REQ_SET_EVMASK
        reply(c, type, {rr[1]}, 0);
        break;
      case 0x2005:  // REQ_DEV_TYPE
        reply(c, type, {kDevTypeSpaceNavigator}, options_.has_device ? 0 : -1);
        break;
      case 0x2000:  // REQ_DEV_NAME
        if (options_.has_device) {
          send_string(c, type, options_.device_name);
        } else {
          reply(c, type, {}, -1);
        }
        break;
      case 0x2002:  // REQ_DEV_NAXES
        reply(c, type, {6}, options_.has_device ? 0 : -1);
        break;
      case 0x2003:  // REQ_DEV_NBUTTONS
        reply(c, type, {2}, options_.has_device ? 0 : -1);
        break;
      default:
        reply(c, type, {}, -1);
    }
  }
}

void FakeSpacenavd::reply(Client& c, std::int32_t type, std::array<std::int32_t, 7> data,
                          std::int32_t status) {
  std::int32_t rr[8] = {type};
  for (int i = 0; i < 6; ++i) rr[i + 1] = data[i];
  rr[7] = status;
  write_all(c.fd, rr, sizeof rr);
}

void FakeSpacenavd::send_string(Client& c, std::int32_t type, const std::string& s) {
  int len = static_cast<int>(s.size());
  const char* p = s.data();
  std::int32_t rr[8] = {type};
  rr[7] = len;
  if (len == 0) {
    write_all(c.fd, rr, sizeof rr);
    return;
  }
  while (len > 0) {
    std::memset(rr + 1, 0, 24);
    std::memcpy(rr + 1, p, len > 24 ? 24 : len);
    write_all(c.fd, rr, sizeof rr);
    p += 24;
    len -= 24;
    rr[7] = len | 0x10000;
  }
}

void FakeSpacenavd::broadcast(const void* data, std::size_t size) {
  if (silent_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& c : clients_)
    if (c.handshaken) write_all(c.fd, data, size);
}

void FakeSpacenavd::send_motion(const std::array<int, 6>& a, int period_ms) {
  const std::int32_t ev[8] = {kUevMotion, a[0], a[1], a[2], a[3], a[4], a[5], period_ms};
  broadcast(ev, sizeof ev);
}

void FakeSpacenavd::send_motion_burst(const std::vector<std::array<int, 6>>& motions) {
  std::vector<std::int32_t> words;
  words.reserve(motions.size() * 8);
  for (const auto& a : motions) {
    const std::int32_t ev[8] = {kUevMotion, a[0], a[1], a[2], a[3], a[4], a[5], 16};
    words.insert(words.end(), ev, ev + 8);
  }
  broadcast(words.data(), words.size() * sizeof(std::int32_t));
}

void FakeSpacenavd::send_button(int button, bool press) {
  const std::int32_t ev[8] = {press ? kUevPress : kUevRelease, button, 0, 0, 0, 0, 0, 0};
  broadcast(ev, sizeof ev);
}

void FakeSpacenavd::send_device(bool added) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    options_.has_device = added;
  }
  // UEV_DEV: op (0 add, 1 remove), id, device type, USB vendor, USB product.
  const std::int32_t ev[8] = {kUevDev, added ? 0 : 1, 0, kDevTypeSpaceNavigator,
                              0x046d,  0xc626,        0, 0};
  broadcast(ev, sizeof ev);
}

bool enter_private_var_run(std::string* dir, std::string* reason) {
  if (::unshare(CLONE_NEWNS) != 0) {
    const int err = errno;
    // Without CAP_SYS_ADMIN, a user namespace (where this user is root) may still allow it.
    const uid_t uid = ::getuid();
    const gid_t gid = ::getgid();
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) {
      *reason = std::string("unshare(CLONE_NEWNS) is not permitted here (") + std::strerror(err) +
                "), nor in a user namespace (" + std::strerror(errno) +
                "): run the test as root or with CAP_SYS_ADMIN";
      return false;
    }
    auto write_file = [](const char* path, const std::string& text) {
      FILE* f = std::fopen(path, "w");
      if (!f) return false;
      const bool ok = std::fputs(text.c_str(), f) >= 0;
      return std::fclose(f) == 0 && ok;
    };
    if (!write_file("/proc/self/setgroups", "deny") ||
        !write_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
      *reason = std::string("cannot map the user into its namespace: ") + std::strerror(errno);
      return false;
    }
  }
  if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    *reason = std::string("cannot make / a private mount: ") + std::strerror(errno);
    return false;
  }
  char tmpl[] = "/tmp/cubedagger-spnav-XXXXXX";
  if (!::mkdtemp(tmpl)) {
    *reason = std::string("mkdtemp failed: ") + std::strerror(errno);
    return false;
  }
  // /var/run is usually a symlink to /run; mount(2) follows it, which is what libspnav sees too.
  if (::mount(tmpl, "/var/run", nullptr, MS_BIND, nullptr) != 0) {
    *reason = std::string("cannot bind-mount a directory on /var/run: ") + std::strerror(errno);
    return false;
  }
  struct stat st {};
  if (::stat("/etc/spnavrc", &st) == 0) {
    const std::string empty = std::string(tmpl) + "/empty-spnavrc";
    if (FILE* f = std::fopen(empty.c_str(), "w")) std::fclose(f);
    if (::mount(empty.c_str(), "/etc/spnavrc", nullptr, MS_BIND, nullptr) != 0) {
      *reason = std::string("cannot hide /etc/spnavrc: ") + std::strerror(errno);
      return false;
    }
  }
  ::unsetenv("SPNAV_SOCKET");
  *dir = tmpl;
  // Leave nothing behind in /tmp: the directory and what the daemons put there go at exit.
  static std::string g_dir;
  g_dir = tmpl;
  std::atexit([] {
    std::error_code ec;
    std::filesystem::remove_all(g_dir, ec);
  });
  return true;
}

}  // namespace cubedagger::devices::testing
