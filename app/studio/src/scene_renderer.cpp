#include "scene_renderer.hpp"

#include <mujoco/mujoco.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "cubedagger/scoop/offscreen_renderer.hpp"

namespace cubedagger::studio {
namespace {

constexpr int kMaxWidth = 1600, kMaxHeight = 1200;

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

void initial_camera(const mjModel* m, int track_body, double distance, mjvCamera& cam) {
  mjv_defaultFreeCamera(m, &cam);
  cam.distance = distance * double(m->stat.extent);
  if (track_body >= 0 && track_body < m->nbody) {
    cam.type = mjCAMERA_TRACKING;
    cam.trackbodyid = track_body;
    cam.distance = std::max(2.5, 0.5 * double(m->stat.extent));
  }
  cam.elevation = -20;
  cam.azimuth = 120;
}

}  // namespace

SceneRenderer::SceneRenderer(const mjModel_* model, int track_body, double distance, double max_fps)
    : track_body_(track_body), distance_(distance), min_period_s_(1.0 / std::max(1.0, max_fps)) {
  if (!model) throw std::invalid_argument("scene renderer: no model");
  mjModel* copy = mj_copyModel(nullptr, model);
  if (!copy) throw std::runtime_error("scene renderer: the model could not be copied");
  model_.reset(copy, mj_deleteModel);
  // The offscreen framebuffer must hold the largest view. A software renderer (llvmpipe) pays
  // for every pixel: a 1024 shadow map instead of MuJoCo's 4096 and no multisampling keep a
  // frame in milliseconds, not seconds (docs/performance.md, "GUI").
  model_->vis.global.offwidth = kMaxWidth;
  model_->vis.global.offheight = kMaxHeight;
  model_->vis.quality.shadowsize = 1024;
  model_->vis.quality.offsamples = 0;
  thread_ = std::thread([this] { run(); });
}

SceneRenderer::~SceneRenderer() {
  quit_.store(true);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    dirty_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SceneRenderer::set_state(const std::vector<double>& qpos) {
  if (int(qpos.size()) != model_->nq) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (qpos == qpos_) return;
    qpos_ = qpos;
    dirty_ = true;
  }
  wake_.notify_one();
}

void SceneRenderer::set_size(QSize size) {
  size = size.boundedTo(QSize(kMaxWidth, kMaxHeight)).expandedTo(QSize(16, 16));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (size == size_) return;
    size_ = size;
    dirty_ = true;
  }
  wake_.notify_one();
}

void SceneRenderer::move_camera(Mouse action, double dx, double dy) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    moves_.push_back({action, dx, dy});
    dirty_ = true;
  }
  wake_.notify_one();
}

void SceneRenderer::reset_camera() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    reset_camera_ = true;
    moves_.clear();
    dirty_ = true;
  }
  wake_.notify_one();
}

QImage SceneRenderer::take_image(std::uint64_t* serial) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (serial_ == *serial) return {};
  *serial = serial_;
  return image_;
}

SceneRenderer::Stats SceneRenderer::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

// What one frame needs from the other threads.
struct SceneRenderer::Work {
  std::vector<double> qpos;  // empty: the pose stays
  QSize size;
  std::vector<Move> moves;
};

// The renderer, current on this thread; null (the error in the stats) where none can be made.
std::unique_ptr<scoop::OffscreenRenderer> SceneRenderer::start_renderer() {
  try {
    auto renderer = std::make_unique<scoop::OffscreenRenderer>(model_, 4000);
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.gl_renderer = renderer->gl_renderer();
    return renderer;
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.error = std::string("no 3-D view: ") + e.what();
    return nullptr;
  }
}

// Waits until there is something to render; false when the view closes.
bool SceneRenderer::wait_for_work(Work& work, mjvCamera& camera) {
  std::unique_lock<std::mutex> lock(mutex_);
  wake_.wait(lock, [&] { return dirty_ || quit_.load(); });
  if (quit_.load()) return false;
  dirty_ = false;
  work.qpos = qpos_;
  work.size = size_;
  work.moves.clear();
  work.moves.swap(moves_);
  if (reset_camera_) {
    initial_camera(model_.get(), track_body_, distance_, camera);
    reset_camera_ = false;
  }
  return true;
}

void SceneRenderer::publish(QImage image, double render_ms, double cpu_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  image_ = std::move(image);
  ++serial_;
  ++stats_.frames;
  stats_.last_render_ms = render_ms;
  stats_.render_cpu_s = cpu_s;
}

void SceneRenderer::run() {
  // The view is the least urgent work of the process: below the control loop, the camera and
  // training (a lower frame rate on a busy machine is fine).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  const double cpu0 = thread_cpu_s();
  const std::unique_ptr<scoop::OffscreenRenderer> renderer = start_renderer();
  if (!renderer) return;
  mjvCamera camera;
  initial_camera(model_.get(), track_body_, distance_, camera);
  Work work;
  auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  while (wait_for_work(work, camera)) {
    for (const Move& mv : work.moves) {
      const int action = mv.action == Mouse::kRotate ? mjMOUSE_ROTATE_V
                         : mv.action == Mouse::kMove ? mjMOUSE_MOVE_V
                                                     : mjMOUSE_ZOOM;
      renderer->move_camera(action, mv.dx, mv.dy, camera);
    }
    const int w = work.size.width(), h = work.size.height();
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<unsigned char>& rgb = renderer->render(work.qpos, 0, camera, w, h);
    // OpenGL's first row is the bottom one. Converted here to the 32-bit format the window
    // paints in, so that showing the image on the GUI thread is a copy of its rows.
    QImage image = QImage(rgb.data(), w, h, w * 3, QImage::Format_RGB888)
                       .convertToFormat(QImage::Format_RGB32);
    image.mirror(false, true);
    const auto t1 = std::chrono::steady_clock::now();
    publish(std::move(image), std::chrono::duration<double, std::milli>(t1 - t0).count(),
            thread_cpu_s() - cpu0);
    // At most max_fps frames per second: sleep out the rest of the period.
    const auto next = last + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(min_period_s_));
    last = std::max(next, t1);
    std::this_thread::sleep_until(last);
  }
}

}  // namespace cubedagger::studio
