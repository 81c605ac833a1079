#pragma once
// MuJoCo's renderer without a window, the one EGL set-up of the project: an EGL context (Mesa's
// surfaceless platform, llvmpipe on machines without a GPU), MuJoCo's scene and offscreen
// framebuffer, pixels read back. It draws the scooping robot's onboard camera (CameraRenderer,
// below) and the studio's 3-D scene view (a free camera the operator orbits).

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cubedagger/scoop/scoop_robot.hpp"

namespace cubedagger::scoop {

/// Owns a GL context current on the thread that constructed it: construct, render() and destroy
/// it on one thread (a camera's or a view's render thread).
class OffscreenRenderer {
 public:
  /// Throws std::runtime_error saying what failed and how to fix it when no EGL display or
  /// OpenGL context with an offscreen framebuffer can be made. `max_geoms`: the scene's capacity.
  explicit OffscreenRenderer(std::shared_ptr<const mjModel> model, int max_geoms = 2000);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  const mjModel* model() const;

  /// Moves `camera` by a mouse motion (mjMOUSE_ROTATE_V, mjMOUSE_MOVE_V, mjMOUSE_ZOOM; dx and dy
  /// as fractions of the view's height), against the last rendered scene.
  void move_camera(int action, double dx, double dy, mjvCamera& camera);

  /// Renders the pose `qpos` (nq entries; empty: the last pose, at first the model's qpos0) at
  /// `time_s` as `camera` sees it, width x height pixels, no larger than the model's offscreen
  /// buffer. Returns the RGB rows, bottom row first (OpenGL's order), valid until the next call.
  const std::vector<unsigned char>& render(const std::vector<double>& qpos, double time_s,
                                           mjvCamera& camera, int width, int height);

  /// The GL renderer string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& gl_renderer() const { return gl_renderer_; }

  /// Whether an EGL display with an OpenGL context can be made here; `reason` says why not.
  static bool egl_available(std::string* reason = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string gl_renderer_;
};

/// A fixed camera of the model as 8-bit BGR frames, top row first: the scooping robot's onboard
/// camera. The same thread rule as OffscreenRenderer.
class CameraRenderer {
 public:
  /// Throws std::runtime_error saying what failed and how to fix it when the camera does not
  /// exist, the model's offscreen buffer (<visual><global offwidth offheight>) is smaller than
  /// width x height, or no EGL display or OpenGL context can be made.
  CameraRenderer(std::shared_ptr<const mjModel> model, int width, int height,
                 const std::string& camera = "front_camera");

  /// Render the scene of `snapshot` (qpos) into `bgr` (height x width, CV_8UC3, top row first).
  void render(const PhysicsSnapshot& snapshot, cv::Mat& bgr);

  const std::string& gl_renderer() const { return renderer_.gl_renderer(); }

 private:
  mjvCamera camera_;  // first: checked before the renderer is made
  int width_, height_;
  OffscreenRenderer renderer_;
  cv::Mat flipped_;
};

}  // namespace cubedagger::scoop
