// Runs with __EGL_VENDOR_LIBRARY_FILENAMES pointing at nothing (see CMakeLists.txt), so libEGL
// finds no driver: the failure must reach the user as a message with the fix, never a crash.
#include <gtest/gtest.h>

#include "cubedagger/scoop/offscreen_renderer.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/scoop/visual_scoop.hpp"

using namespace cubedagger::scoop;
namespace devices = cubedagger::devices;

namespace {

ScoopConfig config() {
  ScoopConfig c;
  c.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  return c;
}

}  // namespace

TEST(NoEgl, AvailabilityCheckSaysWhyAndHowToFix) {
  std::string why;
  EXPECT_FALSE(OffscreenRenderer::egl_available(&why));
  EXPECT_NE(why.find("EGL"), std::string::npos) << why;
  EXPECT_NE(why.find("libegl-mesa0"), std::string::npos) << why;
  EXPECT_NE(why.find("xvfb-run"), std::string::npos) << why;
}

TEST(NoEgl, CameraReportsFailedWithTheFix) {
  ScoopRobot robot(config());
  SimCamera camera(robot);
  camera.start();
  devices::Frame f;
  EXPECT_FALSE(camera.wait_frame(0, f, 10000));
  const devices::DeviceStatus s = camera.status();
  EXPECT_EQ(s.health, devices::Health::kFailed);
  EXPECT_NE(s.message.find("libegl-mesa0"), std::string::npos) << s.message;
  camera.stop();
  EXPECT_EQ(camera.status().health, devices::Health::kFailed);  // stays failed until fixed
}

TEST(NoEgl, VisualEnvironmentRefusesToStart) {
  VisualScoopConfig cfg;
  cfg.robot = config();
  try {
    VisualScoopEnvironment env(cfg);
    FAIL() << "expected a std::runtime_error";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("camera"), std::string::npos) << msg;
    EXPECT_NE(msg.find("libegl-mesa0"), std::string::npos) << msg;
  }
}
