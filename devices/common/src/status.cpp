// Names of device health states, as the log and the GUI show them.

#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices {

const char* to_string(Health h) {
  switch (h) {
    case Health::kOk:
      return "ok";
    case Health::kConnecting:
      return "connecting";
    case Health::kDisconnected:
      return "disconnected";
    case Health::kFailed:
      return "failed";
  }
  return "unknown";
}

}  // namespace cubedagger::devices
