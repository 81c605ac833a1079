#pragma once
// Health of one device, as the GUI and the log show it.

#include <cstdint>
#include <string>

namespace cubedagger::devices {

enum class Health : std::uint8_t {
  kOk = 0,
  kConnecting = 1,    ///< not yet connected, retrying
  kDisconnected = 2,  ///< was connected, lost; retrying
  kFailed = 3,        ///< cannot work until the user acts (bad file, bad configuration)
};
const char* to_string(Health h);

/// `message` says what happened and how to fix it, e.g. "spacenavd is not running: start it with
/// 'sudo systemctl start spacenavd'".
struct DeviceStatus {
  Health health = Health::kConnecting;
  std::string message;
  bool ok() const { return health == Health::kOk; }
};

}  // namespace cubedagger::devices
