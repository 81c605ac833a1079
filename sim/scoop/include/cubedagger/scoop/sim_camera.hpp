#pragma once
// The scooping robot's onboard camera as a devices::Camera: a render thread of its own turns the
// robot's physics snapshots into 640 x 480 BGR frames, so the control thread never waits for GL.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include "cubedagger/devices/camera.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

struct SimCameraConfig {
  int width = 640;   ///< pixels
  int height = 480;  ///< pixels
  /// Frames per second at most (30 like the paper's camera); 0 renders every new snapshot as
  /// soon as it is published (for runs faster than real time).
  double max_fps = 30.0;
  std::string camera = "front_camera";
};

/// Frame::index is the sequence number of the physics snapshot the frame shows
/// (ScoopRobot::snapshot_sequence()), so a consumer can tell which step a frame belongs to.
/// The robot must outlive the camera (stop() or the destructor joins the render thread).
class SimCamera final : public devices::Camera {
 public:
  SimCamera(const ScoopRobot& robot, SimCameraConfig config = {});
  ~SimCamera() override;

  std::string name() const override { return "sim:scoop/" + config_.camera; }
  /// Starts the render thread; the EGL context is made there. A failure shows as
  /// Health::kFailed with the reason and the fix in status().message.
  void start() override;
  void stop() override;
  bool latest(devices::Frame& out) const override;
  devices::DeviceStatus status() const override;
  double fps() const override;

  /// Wait until a frame of snapshot sequence >= `min_index` exists (or the camera failed), then
  /// copy the newest frame into `out`. Returns false on timeout or failure.
  bool wait_frame(std::int64_t min_index, devices::Frame& out, int timeout_ms) const;
  /// Mean wall time of one render (scene update, GL render, read-back, flip, BGR), ms, over the
  /// last 100 frames; and the number of frames rendered since start().
  double mean_render_ms() const;
  std::int64_t frames_rendered() const { return rendered_.load(); }
  /// The GL renderer in use (empty until the render thread made its context).
  std::string gl_renderer() const;

 private:
  void run();

  const ScoopRobot& robot_;
  SimCameraConfig config_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> rendered_{0};

  mutable std::mutex mutex_;
  mutable std::condition_variable frame_cv_;
  devices::Frame newest_;
  devices::DeviceStatus status_;
  std::deque<std::int64_t> stamps_ns_;  ///< capture times over the last second
  std::deque<double> render_ms_;
  std::string gl_renderer_;
};

}  // namespace cubedagger::scoop
