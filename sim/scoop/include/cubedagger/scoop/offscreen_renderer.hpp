#pragma once
// Headless rendering of a MuJoCo camera: an EGL context (Mesa's surfaceless platform, llvmpipe on
// machines without a GPU), MuJoCo's offscreen framebuffer, pixels read back as 8-bit BGR.

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

/// Owns a GL context current on the thread that constructed it: construct, render() and destroy
/// it on one thread (the camera's render thread).
class OffscreenRenderer {
 public:
  /// Throws std::runtime_error saying what failed and how to fix it when no EGL display or
  /// OpenGL context can be made, the camera does not exist, or the model's offscreen buffer
  /// (<visual><global offwidth offheight>) is smaller than width x height.
  OffscreenRenderer(std::shared_ptr<const mjModel> model, int width, int height,
                    const std::string& camera = "front_camera");
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Render the scene of `snapshot` (qpos) into `bgr` (height x width, CV_8UC3, top row first).
  void render(const PhysicsSnapshot& snapshot, cv::Mat& bgr);

  /// The GL renderer string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& gl_renderer() const { return gl_renderer_; }

  /// Whether an EGL display with an OpenGL context can be made here; `reason` says why not.
  static bool egl_available(std::string* reason = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string gl_renderer_;
};

}  // namespace cubedagger::scoop
