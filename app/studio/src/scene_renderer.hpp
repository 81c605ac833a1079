#pragma once
// The 3-D scene view: the simulated world's offscreen renderer (scoop::OffscreenRenderer: an EGL
// context, MuJoCo's offscreen framebuffer, llvmpipe where there is no GPU) on a thread of its
// own, fed with the newest physics state
// (qpos) the loop publishes, and a free camera the operator orbits with the mouse as in MuJoCo's
// simulate. The GUI thread only hands over the state and the mouse motion and draws the newest
// finished image; the control loop never waits for it.

#include <QImage>
#include <QSize>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

struct mjModel_;
struct mjvCamera_;

namespace cubedagger::scoop {
class OffscreenRenderer;
}

namespace cubedagger::studio {

class SceneRenderer {
 public:
  enum class Mouse { kRotate, kMove, kZoom };
  struct Stats {
    std::int64_t frames = 0;    ///< images rendered since start
    double render_cpu_s = 0;    ///< CPU time of the render thread since start
    double last_render_ms = 0;  ///< wall time of the last frame (render and read-back)
    std::string gl_renderer;    ///< e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    std::string error;          ///< why nothing renders (no EGL, ...), empty when fine
  };

  /// Copies `model` (the caller's may be freed afterwards). `track_body` >= 0 makes the camera
  /// follow that body (a running robot); otherwise it looks at the whole model. At most
  /// `max_fps` images per second are rendered, each only when the state, the size or the camera
  /// changed.
  /// `distance` is the camera's initial distance in units of the model's extent.
  SceneRenderer(const mjModel_* model, int track_body = -1, double distance = 1.5,
                double max_fps = 30);
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  /// Any thread: the newest physics state (qpos; other sizes are ignored).
  void set_state(const std::vector<double>& qpos);
  /// The size to render at (device pixels); clamped to 1600 x 1200.
  void set_size(QSize size);
  /// Mouse motion over the view, as fractions of its height (MuJoCo's convention).
  void move_camera(Mouse action, double dx, double dy);
  /// Back to the camera the view started with.
  void reset_camera();

  /// The newest image if it is newer than `*serial` (which is then updated); a null image
  /// otherwise. Cheap: an implicitly shared copy.
  QImage take_image(std::uint64_t* serial) const;
  Stats stats() const;

 private:
  struct Work;
  void run();
  std::unique_ptr<scoop::OffscreenRenderer> start_renderer();
  bool wait_for_work(Work& work, mjvCamera_& camera);
  void publish(QImage image, double render_ms, double cpu_s);

  std::shared_ptr<mjModel_> model_;  // the renderer's own copy
  int track_body_ = -1;
  double distance_ = 1.5;
  double min_period_s_ = 1.0 / 30;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<double> qpos_;  // guarded by mutex_
  bool dirty_ = true;         // guarded by mutex_: something to render
  QSize size_{640, 480};      // guarded by mutex_
  struct Move {
    Mouse action;
    double dx, dy;
  };
  std::vector<Move> moves_;  // guarded by mutex_
  bool reset_camera_ = false;
  QImage image_;  // guarded by mutex_
  std::uint64_t serial_ = 0;
  Stats stats_;  // guarded by mutex_

  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace cubedagger::studio
