#include "scene_renderer.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <mujoco/mujoco.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>

namespace cubedagger::studio {
namespace {

constexpr int kMaxWidth = 1600, kMaxHeight = 1200;

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

std::string egl_problem(const char* what) {
  char code[32];
  std::snprintf(code, sizeof code, " (EGL error 0x%04X)", unsigned(eglGetError()));
  return std::string("no 3-D view: ") + what + code +
         "; install Mesa's EGL and DRI drivers (apt-get install libegl-mesa0 libgl1-mesa-dri)";
}

// A surfaceless EGL context with desktop OpenGL, current on the calling thread (Mesa's
// surfaceless platform first: no X server and no GPU needed).
struct Egl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;

  void create() {
    auto platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    EGLint major = 0, minor = 0;
    if (platform_display) {
      display = platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      if (display != EGL_NO_DISPLAY && !eglInitialize(display, &major, &minor))
        display = EGL_NO_DISPLAY;
    }
    if (display == EGL_NO_DISPLAY) {
      display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
      if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor))
        throw std::runtime_error(egl_problem("no EGL display"));
    }
    const EGLint attribs[] = {EGL_RED_SIZE,
                              8,
                              EGL_GREEN_SIZE,
                              8,
                              EGL_BLUE_SIZE,
                              8,
                              EGL_DEPTH_SIZE,
                              24,
                              EGL_STENCIL_SIZE,
                              8,
                              EGL_SURFACE_TYPE,
                              EGL_PBUFFER_BIT,
                              EGL_RENDERABLE_TYPE,
                              EGL_OPENGL_BIT,
                              EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    if (!eglChooseConfig(display, attribs, &config, 1, &count) || count < 1)
      throw std::runtime_error(egl_problem("no EGL configuration with OpenGL"));
    if (!eglBindAPI(EGL_OPENGL_API))
      throw std::runtime_error(egl_problem("EGL offers no desktop OpenGL"));
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
    if (context == EGL_NO_CONTEXT) throw std::runtime_error(egl_problem("eglCreateContext failed"));
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw std::runtime_error(egl_problem("eglMakeCurrent failed"));
  }
  // The display stays initialised: it is shared per process with the robot's camera renderer.
  ~Egl() {
    if (display == EGL_NO_DISPLAY) return;
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
  }
};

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
  model_ = mj_copyModel(nullptr, model);
  if (!model_) throw std::runtime_error("scene renderer: the model could not be copied");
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
  mj_deleteModel(model_);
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

void SceneRenderer::run() {
  // The view is the least urgent work of the process: below the control loop, the camera and
  // training (a lower frame rate on a busy machine is fine).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  const double cpu0 = thread_cpu_s();
  Egl egl;
  mjData* data = nullptr;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  mjv_defaultScene(&scene);
  mjv_defaultOption(&option);
  mjr_defaultContext(&context);
  bool gl = false;
  try {
    egl.create();
    const char* name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    data = mj_makeData(model_);
    mjv_makeScene(model_, &scene, 4000);
    mjr_makeContext(model_, &context, mjFONTSCALE_100);
    gl = true;
    mjr_setBuffer(mjFB_OFFSCREEN, &context);
    if (context.currentBuffer != mjFB_OFFSCREEN)
      throw std::runtime_error("no 3-D view: the OpenGL context has no offscreen framebuffer");
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.gl_renderer = name ? name : "unknown";
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.error = e.what();
    quit_.store(true);
  }
  initial_camera(model_, track_body_, distance_, camera);
  if (data) mj_forward(model_, data);

  std::vector<unsigned char> rgb;
  auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  while (!quit_.load()) {
    QSize size;
    std::vector<Move> moves;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return dirty_ || quit_.load(); });
      if (quit_.load()) break;
      dirty_ = false;
      if (!qpos_.empty()) std::copy(qpos_.begin(), qpos_.end(), data->qpos);
      size = size_;
      moves.swap(moves_);
      if (reset_camera_) {
        initial_camera(model_, track_body_, distance_, camera);
        reset_camera_ = false;
      }
    }
    // Positions only: body frames, then camera and light frames.
    mj_kinematics(model_, data);
    mj_comPos(model_, data);
    mj_camlight(model_, data);
    for (const Move& mv : moves) {
      const int action = mv.action == Mouse::kRotate ? mjMOUSE_ROTATE_V
                         : mv.action == Mouse::kMove ? mjMOUSE_MOVE_V
                                                     : mjMOUSE_ZOOM;
      mjv_moveCamera(model_, action, mv.dx, mv.dy, &scene, &camera);
    }
    mjv_updateScene(model_, data, &option, nullptr, &camera, mjCAT_ALL, &scene);
    const auto t0 = std::chrono::steady_clock::now();
    const mjrRect viewport{0, 0, size.width(), size.height()};
    mjr_render(viewport, &scene, &context);
    rgb.resize(std::size_t(size.width()) * std::size_t(size.height()) * 3);
    mjr_readPixels(rgb.data(), nullptr, viewport, &context);
    // OpenGL's first row is the bottom one. Converted here to the 32-bit format the window
    // paints in, so that showing the image on the GUI thread is a copy of its rows.
    QImage image =
        QImage(rgb.data(), size.width(), size.height(), size.width() * 3, QImage::Format_RGB888)
            .convertToFormat(QImage::Format_RGB32);
    image.mirror(false, true);
    const auto t1 = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      image_ = std::move(image);
      ++serial_;
      ++stats_.frames;
      stats_.last_render_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
      stats_.render_cpu_s = thread_cpu_s() - cpu0;
    }
    // At most max_fps frames per second: sleep out the rest of the period.
    const auto next = last + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(min_period_s_));
    last = std::max(next, t1);
    std::this_thread::sleep_until(last);
  }
  if (gl) {
    mjr_freeContext(&context);
    mjv_freeScene(&scene);
  }
  if (data) mj_deleteData(data);
}

}  // namespace cubedagger::studio
