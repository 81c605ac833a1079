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

struct EglContext {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;

  // Mesa's surfaceless platform first (no X server, no GPU needed), then the default display.
  void create() {
    auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    EGLint major = 0, minor = 0;
    if (get_platform_display != nullptr) {
      display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      if (display != EGL_NO_DISPLAY && !eglInitialize(display, &major, &minor)) {
        display = EGL_NO_DISPLAY;
      }
    }
    if (display == EGL_NO_DISPLAY) {
      display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
      if (display == EGL_NO_DISPLAY) throw std::runtime_error(egl_error("no EGL display"));
      if (!eglInitialize(display, &major, &minor)) {
        display = EGL_NO_DISPLAY;
        throw std::runtime_error(egl_error("eglInitialize failed"));
      }
    }
    const EGLint config_attribs[] = {EGL_RED_SIZE,
                                     8,
                                     EGL_GREEN_SIZE,
                                     8,
                                     EGL_BLUE_SIZE,
                                     8,
                                     EGL_ALPHA_SIZE,
                                     8,
                                     EGL_DEPTH_SIZE,
                                     24,
                                     EGL_STENCIL_SIZE,
                                     8,
                                     EGL_COLOR_BUFFER_TYPE,
                                     EGL_RGB_BUFFER,
                                     EGL_SURFACE_TYPE,
                                     EGL_PBUFFER_BIT,
                                     EGL_RENDERABLE_TYPE,
                                     EGL_OPENGL_BIT,
                                     EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    if (!eglChooseConfig(display, config_attribs, &config, 1, &count) || count < 1) {
      destroy();
      throw std::runtime_error(egl_error("no EGL configuration with OpenGL and 24-bit depth"));
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      destroy();
      throw std::runtime_error(egl_error("the EGL display does not offer desktop OpenGL"));
    }
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
    if (context == EGL_NO_CONTEXT) {
      destroy();
      throw std::runtime_error(egl_error("eglCreateContext failed"));
    }
    // No surface: MuJoCo draws into its own offscreen framebuffer object.
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
      destroy();
      throw std::runtime_error(egl_error("eglMakeCurrent without a surface failed"));
    }
  }

  // The display is left initialised: EGL displays are per process and eglTerminate is not
  // reference counted, so terminating here would pull the display from under another camera's
  // render thread (or from under a concurrent egl_available() check).
  void destroy() {
    if (display == EGL_NO_DISPLAY) return;
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    display = EGL_NO_DISPLAY;
    context = EGL_NO_CONTEXT;
  }
};

}  // namespace

struct OffscreenRenderer::Impl {
  std::shared_ptr<const mjModel> model;
  int width = 0, height = 0;
  EglContext egl;
  mjData* data = nullptr;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  bool gl_ready = false;
  std::vector<unsigned char> rgb;
  cv::Mat flipped;

  ~Impl() {
    if (gl_ready) {
      mjr_freeContext(&context);
      mjv_freeScene(&scene);
    }
    if (data != nullptr) mj_deleteData(data);
    egl.destroy();
  }
};

OffscreenRenderer::OffscreenRenderer(std::shared_ptr<const mjModel> model, int width, int height,
                                     const std::string& camera)
    : impl_(std::make_unique<Impl>()) {
  if (!model) throw std::invalid_argument("offscreen renderer: no model");
  if (width <= 0 || height <= 0) throw std::invalid_argument("offscreen renderer: bad size");
  Impl& r = *impl_;
  r.model = std::move(model);
  r.width = width;
  r.height = height;
  const mjModel* m = r.model.get();
  const int cam = mj_name2id(m, mjOBJ_CAMERA, camera.c_str());
  if (cam < 0) {
    throw std::runtime_error("offscreen renderer: the model has no camera '" + camera +
                             "'; fix: add it to the MJCF model or name an existing camera");
  }
  if (m->vis.global.offwidth < width || m->vis.global.offheight < height) {
    throw std::runtime_error("offscreen renderer: the model's offscreen buffer is " +
                             std::to_string(m->vis.global.offwidth) + "x" +
                             std::to_string(m->vis.global.offheight) + ", smaller than " +
                             std::to_string(width) + "x" + std::to_string(height) +
                             "; fix: set <visual><global offwidth offheight> in the model");
  }
  r.egl.create();
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  gl_renderer_ = renderer ? renderer : "unknown";

  r.data = mj_makeData(m);
  mjv_defaultScene(&r.scene);
  mjv_defaultCamera(&r.camera);
  mjv_defaultOption(&r.option);
  mjr_defaultContext(&r.context);
  mjv_makeScene(m, &r.scene, 2000);
  mjr_makeContext(m, &r.context, mjFONTSCALE_100);
  r.gl_ready = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r.context);
  if (r.context.currentBuffer != mjFB_OFFSCREEN) {
    throw std::runtime_error(
        "offscreen renderer: the OpenGL context has no offscreen framebuffer support; fix: " +
        std::string(kEglFix));
  }
  r.camera.type = mjCAMERA_FIXED;
  r.camera.fixedcamid = cam;
  r.rgb.resize(std::size_t(width) * std::size_t(height) * 3);
}

OffscreenRenderer::~OffscreenRenderer() = default;

void OffscreenRenderer::render(const PhysicsSnapshot& snapshot, cv::Mat& bgr) {
  Impl& r = *impl_;
  const mjModel* m = r.model.get();
  if (int(snapshot.qpos.size()) != m->nq) {
    throw std::invalid_argument("offscreen renderer: snapshot has " +
                                std::to_string(snapshot.qpos.size()) + " qpos entries, expected " +
                                std::to_string(m->nq));
  }
  std::copy(snapshot.qpos.begin(), snapshot.qpos.end(), r.data->qpos);
  r.data->time = snapshot.time_s;
  // Positions only: body frames, then camera and light frames.
  mj_kinematics(m, r.data);
  mj_comPos(m, r.data);
  mj_camlight(m, r.data);
  mjv_updateScene(m, r.data, &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
  const mjrRect viewport{0, 0, r.width, r.height};
  mjr_render(viewport, &r.scene, &r.context);
  mjr_readPixels(r.rgb.data(), nullptr, viewport, &r.context);
  // OpenGL's first row is the bottom one; frames are BGR.
  const cv::Mat rgb(r.height, r.width, CV_8UC3, r.rgb.data());
  cv::flip(rgb, r.flipped, 0);
  cv::cvtColor(r.flipped, bgr, cv::COLOR_RGB2BGR);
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

}  // namespace cubedagger::scoop
