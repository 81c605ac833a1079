#pragma once
// Six-axis teaching input (SpaceMouse, keyboard/mouse fallback, simulated human). Every
// implementation reads on its own thread and keeps the latest value; latest() never blocks.

#include <array>
#include <cstdint>
#include <mutex>
#include <string>

#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices {

struct InputState {
  /// Normalised axes in [-1, 1] after mapping, sign, dead zone and scale:
  /// x, y, z (translation) then rx, ry, rz (rotation).
  std::array<double, 6> axes{};
  std::uint32_t buttons = 0;  ///< bit b set while button b is held
  bool connected = false;
  bool deadman_ok = true;     ///< false while the configured deadman button is released
  std::int64_t stamp_ns = 0;  ///< steady-clock time of the newest event
  std::int64_t events = 0;    ///< events received since start
};

class InputDevice {
 public:
  virtual ~InputDevice() = default;
  virtual std::string name() const = 0;
  virtual void start() = 0;  ///< starts the reader thread; never throws for a missing device
  virtual void stop() = 0;
  /// The latest state; axes are zero whenever the device is disconnected or the deadman released.
  virtual InputState latest() const = 0;
  virtual DeviceStatus status() const = 0;
};

/// A latest-value mailbox for InputDevice implementations: the producer (reader thread, GUI key
/// handler) publishes whole states, the control loop copies the newest one. The lock is held only
/// for a copy of a few dozen bytes, so latest() never waits longer than that copy.
class InputMailbox {
 public:
  void publish(const InputState& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = s;
  }
  InputState latest() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return state_;
  }

 private:
  mutable std::mutex mutex_;
  InputState state_;
};

}  // namespace cubedagger::devices
