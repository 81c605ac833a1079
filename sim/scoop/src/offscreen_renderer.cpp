#include "cubedagger/scoop/offscreen_renderer.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>

#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace cubedagger::scoop {
namespace {

const char* const kEglFix =
    "install Mesa's EGL and DRI drivers (apt-get install libegl-mesa0 libgl1-mesa-dri), or, "
    "where EGL cannot work, run the program under Xvfb (xvfb-run -a <command>) with "
    "EGL_PLATFORM=x11";

std::string egl_error(const char* what) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), " (EGL error 0x%04X)", unsigned(eglGetError()));
  return std::string("offscreen renderer: ") + what + buf + "; fix: " + kEglFix;
}

// Mesa's surfaceless platform first (no X server, no GPU needed), then the default display.
EGLDisplay open_display() {
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  EGLint major = 0, minor = 0;
  if (get_platform_display != nullptr) {
    EGLDisplay display =
        get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display != EGL_NO_DISPLAY && eglInitialize(display, &major, &minor)) return display;
  }
  EGLDisplay display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (display == EGL_NO_DISPLAY) throw std::runtime_error(egl_error("no EGL display"));
  if (!eglInitialize(display, &major, &minor)) {
    throw std::runtime_error(egl_error("eglInitialize failed"));
  }
  return display;
}

// 8-bit RGBA with a 24-bit depth and an 8-bit stencil buffer, desktop OpenGL; nullptr if none.
EGLConfig choose_config(EGLDisplay display) {
  // Attribute and value pairs, ended by EGL_NONE.
  const EGLint attribs[][2] = {{EGL_RED_SIZE, 8},
                               {EGL_GREEN_SIZE, 8},
                               {EGL_BLUE_SIZE, 8},
                               {EGL_ALPHA_SIZE, 8},
                               {EGL_DEPTH_SIZE, 24},
                               {EGL_STENCIL_SIZE, 8},
                               {EGL_COLOR_BUFFER_TYPE, EGL_RGB_BUFFER},
                               {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT},
                               {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT},
                               {EGL_NONE, EGL_NONE}};
  EGLConfig config = nullptr;
  EGLint count = 0;
  if (!eglChooseConfig(display, &attribs[0][0], &config, 1, &count) || count < 1) return nullptr;
  return config;
}

struct EglContext {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;

  // An OpenGL context current on the calling thread, without a surface: MuJoCo draws into its
  // own offscreen framebuffer object.
  void create() {
    display = open_display();
    const EGLConfig config = choose_config(display);
    if (config == nullptr) {
      fail("no EGL configuration with OpenGL and 24-bit depth");
    }
    if (!eglBindAPI(EGL_OPENGL_API)) fail("the EGL display does not offer desktop OpenGL");
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
    if (context == EGL_NO_CONTEXT) fail("eglCreateContext failed");
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      fail("eglMakeCurrent without a surface failed");
    }
  }

  [[noreturn]] void fail(const char* what) {
    const std::string message = egl_error(what);  // before destroy() resets the EGL error
    destroy();
    throw std::runtime_error(message);
  }

  // The display is left initialised: EGL displays are per process and eglTerminate is not
  // reference counted, so terminating here would pull the display from under another renderer's
  // thread (or from under a concurrent egl_available() check).
  void destroy() {
    if (display == EGL_NO_DISPLAY) return;
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    display = EGL_NO_DISPLAY;
    context = EGL_NO_CONTEXT;
  }
};

// The model's fixed camera `name`, checked against the frame size; throws with the fix.
mjvCamera fixed_camera(const mjModel* m, int width, int height, const std::string& name) {
  if (m == nullptr) throw std::invalid_argument("offscreen renderer: no model");
  if (width <= 0 || height <= 0) throw std::invalid_argument("offscreen renderer: bad size");
  const int id = mj_name2id(m, mjOBJ_CAMERA, name.c_str());
  if (id < 0) {
    throw std::runtime_error("offscreen renderer: the model has no camera '" + name +
                             "'; fix: add it to the MJCF model or name an existing camera");
  }
  if (m->vis.global.offwidth < width || m->vis.global.offheight < height) {
    throw std::runtime_error("offscreen renderer: the model's offscreen buffer is " +
                             std::to_string(m->vis.global.offwidth) + "x" +
                             std::to_string(m->vis.global.offheight) + ", smaller than " +
                             std::to_string(width) + "x" + std::to_string(height) +
                             "; fix: set <visual><global offwidth offheight> in the model");
  }
  mjvCamera camera;
  mjv_defaultCamera(&camera);
  camera.type = mjCAMERA_FIXED;
  camera.fixedcamid = id;
  return camera;
}

// A pose must give every qpos entry of the model.
void check_pose(std::size_t entries, const mjModel* m) {
  if (int(entries) != m->nq) {
    throw std::invalid_argument("offscreen renderer: snapshot has " + std::to_string(entries) +
                                " qpos entries, expected " + std::to_string(m->nq));
  }
}

}  // namespace

struct OffscreenRenderer::Impl {
  std::shared_ptr<const mjModel> model;
  EglContext egl;
  mjData* data = nullptr;
  mjvScene scene;
  mjvOption option;
  mjrContext context;
  bool gl_ready = false;
  std::vector<unsigned char> rgb;

  ~Impl() {
    if (gl_ready) {
      mjr_freeContext(&context);
      mjv_freeScene(&scene);
    }
    if (data != nullptr) mj_deleteData(data);
    egl.destroy();
  }
};

OffscreenRenderer::OffscreenRenderer(std::shared_ptr<const mjModel> model, int max_geoms)
    : impl_(std::make_unique<Impl>()) {
  if (!model) throw std::invalid_argument("offscreen renderer: no model");
  Impl& r = *impl_;
  r.model = std::move(model);
  const mjModel* m = r.model.get();
  r.egl.create();
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  gl_renderer_ = renderer ? renderer : "unknown";

  r.data = mj_makeData(m);
  mjv_defaultScene(&r.scene);
  mjv_defaultOption(&r.option);
  mjr_defaultContext(&r.context);
  mjv_makeScene(m, &r.scene, max_geoms);
  mjr_makeContext(m, &r.context, mjFONTSCALE_100);
  r.gl_ready = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context);
  if (r.context.currentBuffer != mjFB_OFFSCREEN) {
    throw std::runtime_error(
        "offscreen renderer: the OpenGL context has no offscreen framebuffer support; fix: " +
        std::string(kEglFix));
  }
}

OffscreenRenderer::~OffscreenRenderer() = default;

const mjModel* OffscreenRenderer::model() const { return impl_->model.get(); }

void OffscreenRenderer::move_camera(int action, double dx, double dy, mjvCamera& camera) {
  mjv_moveCamera(impl_->model.get(), action, dx, dy, &impl_->scene, &camera);
}

const std::vector<unsigned char>& OffscreenRenderer::render(const std::vector<double>& qpos,
                                                            double time_s, mjvCamera& camera,
                                                            int width, int height) {
  Impl& r = *impl_;
  const mjModel* m = r.model.get();
  if (!qpos.empty()) check_pose(qpos.size(), m);
  if (width <= 0 || height <= 0 || width > m->vis.global.offwidth ||
      height > m->vis.global.offheight) {
    throw std::invalid_argument("offscreen renderer: " + std::to_string(width) + "x" +
                                std::to_string(height) + " does not fit the offscreen buffer");
  }
  std::copy(qpos.begin(), qpos.end(), r.data->qpos);
  r.data->time = time_s;
  // Positions only: body frames, then camera and light frames.
  mj_kinematics(m, r.data);
  mj_comPos(m, r.data);
  mj_camlight(m, r.data);
  mjv_updateScene(m, r.data, &r.option, nullptr, &camera, mjCAT_ALL, &r.scene);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &r.scene, &r.context);
  r.rgb.resize(std::size_t(width) * std::size_t(height) * 3);
  mjr_readPixels(r.rgb.data(), nullptr, viewport, &r.context);
  return r.rgb;
}

bool OffscreenRenderer::egl_available(std::string* reason) {
  EglContext egl;
  try {
    egl.create();
  } catch (const std::runtime_error& e) {
    if (reason != nullptr) *reason = e.what();
    return false;
  }
  egl.destroy();
  return true;
}

CameraRenderer::CameraRenderer(std::shared_ptr<const mjModel> model, int width, int height,
                               const std::string& camera)
    : camera_(fixed_camera(model.get(), width, height, camera)),
      width_(width),
      height_(height),
      renderer_(std::move(model)) {}

void CameraRenderer::render(const PhysicsSnapshot& snapshot, cv::Mat& bgr) {
  check_pose(snapshot.qpos.size(), renderer_.model());
  const std::vector<unsigned char>& rgb_rows =
      renderer_.render(snapshot.qpos, snapshot.time_s, camera_, width_, height_);
  // OpenGL's first row is the bottom one; frames are BGR.
  const cv::Mat rgb(height_, width_, CV_8UC3, const_cast<unsigned char*>(rgb_rows.data()));
  cv::flip(rgb, flipped_, 0);
  cv::cvtColor(flipped_, bgr, cv::COLOR_RGB2BGR);
}

}  // namespace cubedagger::scoop
