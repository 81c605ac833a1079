#pragma once
// Cameras: a V4L2 device, a video file, a stream URL, or a simulated robot's onboard camera.
// The newest frame wins: a reader thread keeps only the latest one.

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "cubedagger/devices/status.hpp"

namespace cubedagger::devices {

struct Frame {
  cv::Mat image;              ///< 8-bit BGR
  std::int64_t index = -1;    ///< increasing frame number since start
  std::int64_t stamp_ns = 0;  ///< steady-clock time of capture
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual std::string name() const = 0;
  virtual void start() = 0;
  virtual void stop() = 0;
  /// Copy the newest frame into `out` if its index is newer than out.index; returns true if so.
  virtual bool latest(Frame& out) const = 0;
  virtual DeviceStatus status() const = 0;
  virtual double fps() const = 0;  ///< measured frame rate over the last second
};

}  // namespace cubedagger::devices
