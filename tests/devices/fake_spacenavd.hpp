#pragma once
// A test double of spacenavd that speaks its UNIX-socket protocol (v1) to real libspnav clients:
// the 4-byte protocol handshake, 8 x int32 requests and replies (status in word 6, strings in
// 24-byte chunks), and 8 x int32 events. Tests drive it to send motion, buttons, device add /
// remove, to die (close everything) and to come back.

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace cubedagger::devices::testing {

class FakeSpacenavd {
 public:
  struct Options {
    bool has_device = true;
    std::string device_name = "SpaceNavigator (fake)";
    int protocol = 1;  ///< 0 = never answer the handshake (a daemon older than 0.8)
  };
  FakeSpacenavd(std::string socket_path, Options options);
  ~FakeSpacenavd();

  /// Bind, listen and serve on a thread of its own. Throws std::runtime_error on failure.
  void start();
  /// Die: close the clients and the listening socket; `remove_socket` false leaves a stale
  /// socket file behind as a crashed daemon does.
  void kill(bool remove_socket = true);

  /// Clients that completed the protocol handshake and are still connected.
  int clients() const;
  /// Connections accepted since construction (probes included).
  int accepted() const { return accepted_.load(); }
  /// Requests received from all clients since construction (a client that keeps querying the
  /// daemon while teaching loses events: tests check this stays constant).
  int total_requests() const { return total_requests_.load(); }

  void send_motion(const std::array<int, 6>& axes, int period_ms = 16);
  void send_button(int button, bool press);
  void send_device(bool added);
  /// Many motion events in one write (the reader finds them all pending at once).
  void send_motion_burst(const std::vector<std::array<int, 6>>& motions);

  void set_has_device(bool v);
  /// A hung daemon: the connections stay open but nothing is answered or sent any more (new
  /// clients are accepted and never answered either, not even the handshake).
  void set_silent(bool v) { silent_ = v; }
  /// Bytes written as they are to every client (junk, a partial event).
  void send_raw(const void* data, std::size_t size) { broadcast(data, size); }
  /// Liveness requests (GET_SENS) answered; they are not counted in total_requests().
  int heartbeats() const { return heartbeats_.load(); }

 private:
  struct Client {
    int fd = -1;
    bool handshaken = false;
    bool v0 = false;
    std::vector<char> buf;
  };
  void serve();
  void handle(Client& c);
  void reply(Client& c, std::int32_t type, std::array<std::int32_t, 7> data, std::int32_t status);
  void send_string(Client& c, std::int32_t type, const std::string& s);
  void broadcast(const void* data, std::size_t size);

  std::string path_;
  Options options_;
  int listen_fd_ = -1;
  int wake_[2] = {-1, -1};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<Client> clients_;
  std::atomic<int> accepted_{0};
  std::atomic<int> total_requests_{0};
  std::atomic<int> heartbeats_{0};
  std::atomic<bool> silent_{false};
};

/// Run the current process in a private mount namespace with a fresh temporary directory
/// bind-mounted on /var/run (and an empty /etc/spnavrc if one exists), so that a FakeSpacenavd
/// can serve libspnav's fixed socket path without touching the machine's spacenavd. Must be
/// called while the process has a single thread. Without CAP_SYS_ADMIN it tries an unprivileged
/// user namespace. Returns false with the reason when the kernel allows neither. `dir` receives
/// the temporary directory.
bool enter_private_var_run(std::string* dir, std::string* reason);

}  // namespace cubedagger::devices::testing
