#pragma once
// A 3Dconnexion SpaceMouse (or any 6-DoF device spacenavd supports) on spacenavd's UNIX socket.
// libspnav opens the connection and makes the requests of the connection; after that a reader
// thread of its own reads the socket itself: it frames the 32-byte records (a record is decoded
// only while the stream is aligned and every record of the batch is valid; malformed data makes
// it reconnect to resynchronise), and it sends a liveness request (GET_SENS) every
// heartbeat_ms, so a daemon that stops answering is a fault within silence_ms. latest() never
// blocks and never talks to the daemon.
//
// libspnav keeps one connection per process (global state), so at most one SpaceMouse may be
// started at a time; a second one reports Health::kFailed and names the reason.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/devices/input.hpp"
#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices {

/// How raw device counts become normalised axes. Saved and loaded as a small "key = value" text
/// file (see docs/devices.md for the format).
struct SpaceMouseConfig {
  /// Output axis i (x y z rx ry rz) reads device axis axis_map[i]; must be a permutation of 0..5.
  std::array<int, 6> axis_map{0, 1, 2, 3, 4, 5};
  /// +1 or -1 per output axis (applied after the mapping).
  std::array<double, 6> sign{1, 1, 1, 1, 1, 1};
  /// Gain per output axis, applied after the dead zone; the result is clamped to [-1, 1].
  std::array<double, 6> scale{1, 1, 1, 1, 1, 1};
  /// Rate control (robots whose action is a pose target): speed of the target at full
  /// deflection per output axis, in normalised action units per second (the range [-1, 1] is 2
  /// units wide), in (0, 10].
  std::array<double, 6> speed{0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  /// Raw device counts that correspond to 1.0 (a SpaceNavigator reaches about +-350).
  double full_scale = 350.0;
  /// Fraction of full scale around zero that reads as zero; the rest is rescaled so the output is
  /// continuous: (|v| - dead_zone) / (1 - dead_zone). In [0, 1).
  double dead_zone = 0.05;
  /// Button that must be held for the axes to be non-zero; -1 = no deadman.
  int deadman_button = -1;

  /// Parse the text form. Throws std::invalid_argument naming `origin`, the line and the fix.
  static SpaceMouseConfig parse(const std::string& text, const std::string& origin = "<text>");
  /// Read and parse a file. Throws std::runtime_error if it cannot be read, std::invalid_argument
  /// if it is malformed.
  static SpaceMouseConfig load(const std::string& path);
  /// The text form (round-trips through parse()).
  std::string to_text() const;
  /// Write to_text() to `path` (via a temporary file and rename), creating the parent directory
  /// if needed. Throws std::runtime_error.
  void save(const std::string& path) const;
  /// Check the values; throws std::invalid_argument naming the bad field and its allowed range.
  void validate() const;
};

/// Load `path` if it exists. A missing file gives the defaults silently; an unreadable or malformed
/// one gives the defaults and a message in `*error` (the file is left untouched so the user can
/// fix it).
SpaceMouseConfig load_spacemouse_config_or_defaults(const std::string& path, std::string* error);

/// Where the application keeps the SpaceMouse settings:
/// $XDG_CONFIG_HOME/cubedagger-studio/spacemouse.ini, else
/// ~/.config/cubedagger-studio/spacemouse.ini
/// ("" if neither variable is set).
std::string default_spacemouse_config_path();

/// Raw device counts (x y z rx ry rz as spacenavd reports them) to normalised axes in [-1, 1].
std::array<double, 6> shape_spacemouse_axes(const SpaceMouseConfig& config,
                                            const std::array<int, 6>& raw);

/// The sockets libspnav 1.0 tries, in its order: $SPNAV_SOCKET if set, the "socket = ..." line of
/// /etc/spnavrc if present, then /var/run/spnav.sock (always last).
std::vector<std::string> spacenavd_socket_paths();

class SpaceMouse final : public InputDevice {
 public:
  struct Options {
    /// Period between connection attempts while spacenavd is absent (ms); keeps reconnection
    /// within 2 s of the daemon coming back.
    int retry_ms = 500;
    /// Longest sleep of the reader between checks of the stop flag and the socket (ms).
    int poll_ms = 100;
    /// Called by the reader thread each time the socket becomes readable, before it drains the
    /// events (tests use it to simulate a slow reader). Empty by default.
    std::function<void()> before_drain;
    /// Period of the liveness request (ms) and the longest wait for its reply (ms) before the
    /// daemon is declared hung: a silent daemon is a fault within silence_ms + heartbeat_ms.
    int heartbeat_ms = 200;
    int silence_ms = 600;
    /// Longest time a partial record may wait for the rest of its bytes (ms); longer, and the
    /// stream is taken as misaligned: the reader reconnects.
    int misaligned_ms = 50;
  };

  explicit SpaceMouse(SpaceMouseConfig config = {});
  SpaceMouse(SpaceMouseConfig config, Options options);
  ~SpaceMouse() override;
  SpaceMouse(const SpaceMouse&) = delete;
  SpaceMouse& operator=(const SpaceMouse&) = delete;

  std::string name() const override;
  void start() override;
  void stop() override;
  InputState latest() const override;
  DeviceStatus status() const override;

  /// Replace the axis shaping; takes effect with the next event (no daemon call is made).
  void set_config(const SpaceMouseConfig& config);
  SpaceMouseConfig config() const;

  /// The latest raw counts, before mapping and scaling (for calibration screens).
  std::array<int, 6> raw_axes() const;
  /// Number of successful connections to spacenavd since start (1 after the first one).
  std::int64_t connections() const { return connections_.load(); }
  /// Connection attempts since start (paced by Options::retry_ms while the daemon is away).
  std::int64_t connect_attempts() const { return attempts_.load(); }
  /// Requests sent to the daemon since start while connecting (liveness checks not included).
  std::int64_t daemon_requests() const { return daemon_requests_.load(); }
  /// Liveness requests sent, and replies received, since start.
  std::int64_t heartbeats_sent() const { return heartbeats_sent_.load(); }
  std::int64_t heartbeats_answered() const { return heartbeats_answered_.load(); }
  /// Reconnections made to resynchronise after malformed data, since start.
  std::int64_t resyncs() const { return resyncs_.load(); }

 private:
  void run();
  bool try_connect();
  void disconnect(Health health, const std::string& message);
  void read_socket(std::int64_t now);
  bool decode_records();
  void heartbeat(std::int64_t now);
  void publish_locked();
  void set_status(Health health, const std::string& message);

  Options options_;
  mutable std::mutex mutex_;  // guards everything below except the atomics and the mailbox
  SpaceMouseConfig config_;
  DeviceStatus status_;
  std::string device_name_;
  std::array<int, 6> raw_{};
  std::uint32_t buttons_ = 0;
  bool connected_ = false;  // connected to the daemon and a device is present
  std::int64_t events_ = 0;
  std::int64_t stamp_ns_ = 0;
  InputMailbox mailbox_;

  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> connections_{0};
  std::atomic<std::int64_t> attempts_{0};
  std::atomic<std::int64_t> daemon_requests_{0};
  std::atomic<std::int64_t> heartbeats_sent_{0}, heartbeats_answered_{0}, resyncs_{0};
  // Reader thread only.
  std::vector<std::uint8_t> rx_;       // bytes received, not yet decoded
  std::int64_t misaligned_since_ = 0;  // when rx_ last held a partial record (0: aligned)
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t heartbeat_pending_since_ = 0;  // 0: no liveness request unanswered
  int wake_fd_ = -1;                          // eventfd that interrupts the reader's poll on stop()
  bool owns_library_ = false;
  bool daemon_connected_ = false;  // reader thread only
  std::thread thread_;
};

}  // namespace cubedagger::devices
