#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "cubedagger/scoop/offscreen_renderer.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/scoop/visual_scoop.hpp"

using cubedagger::Vec;
using cubedagger::VecF;
using namespace cubedagger::scoop;
namespace devices = cubedagger::devices;

namespace {

ScoopConfig config() {
  ScoopConfig c;
  c.model_path = std::string(CUBEDAGGER_RESOURCE_DIR) + "/models/scoop.xml";
  return c;
}

// Skip (with the reason) only where no EGL display exists at all.
#define REQUIRE_EGL()                                                               \
  do {                                                                              \
    std::string why;                                                                \
    if (!OffscreenRenderer::egl_available(&why)) GTEST_SKIP() << "no EGL: " << why; \
  } while (0)

// Fraction of pixels whose BGR is close to `bgr`.
double fraction_near(const cv::Mat& img, cv::Vec3b bgr, int tol) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - bgr[0]) <= tol && std::abs(p[1] - bgr[1]) <= tol &&
          std::abs(p[2] - bgr[2]) <= tol) {
        ++n;
      }
    }
  }
  return double(n) / double(img.total());
}

// Pixels that are clearly red (the front ball) / orange (the net).
int count_red(const cv::Mat& img, int row0, int row1) {
  int n = 0;
  for (int y = row0; y < row1; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p[2] > 150 && p[1] < 80 && p[0] < 80) ++n;
    }
  }
  return n;
}
int count_orange(const cv::Mat& img, int row0, int row1) {
  int n = 0;
  for (int y = row0; y < row1; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p[2] > 180 && p[1] > 90 && p[1] < 200 && p[0] < 80) ++n;
    }
  }
  return n;
}

}  // namespace

TEST(SimCamera, RendersANonBlank640x480FrameHeadless) {
  REQUIRE_EGL();
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(0, obs);
  SimCameraConfig cfg;
  cfg.max_fps = 0;
  SimCamera camera(robot, cfg);
  EXPECT_EQ(camera.status().health, devices::Health::kConnecting);
  camera.start();
  devices::Frame frame;
  ASSERT_TRUE(camera.wait_frame(robot.snapshot_sequence(), frame, 20000))
      << camera.status().message;
  EXPECT_TRUE(camera.status().ok()) << camera.status().message;
  ASSERT_EQ(frame.image.cols, 640);
  ASSERT_EQ(frame.image.rows, 480);
  ASSERT_EQ(frame.image.type(), CV_8UC3);
  cv::Scalar mean, stddev;
  cv::meanStdDev(frame.image, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0);          // not one flat color
  EXPECT_LT(fraction_near(frame.image, {0, 0, 0}, 10), 0.05);  // not black
  // Upright and BGR: sky (light blue, B > R) on top, the orange net at the bottom, the red front
  // ball in between.
  const cv::Vec3b sky = frame.image.at<cv::Vec3b>(5, 320);
  EXPECT_GT(sky[0], sky[2]) << "top row should be sky (is the image flipped or RGB?)";
  EXPECT_GT(count_orange(frame.image, 380, 480), 5000);
  EXPECT_EQ(count_orange(frame.image, 0, 100), 0);
  EXPECT_GT(count_red(frame.image, 100, 380), 200);
  EXPECT_FALSE(camera.gl_renderer().empty());

  // latest() hands out a frame once, then only newer ones.
  devices::Frame f;
  EXPECT_TRUE(camera.latest(f));
  EXPECT_FALSE(camera.latest(f));
  camera.stop();
  EXPECT_EQ(camera.status().health, devices::Health::kDisconnected);
}

TEST(SimCamera, FollowsThePhysicsSnapshots) {
  REQUIRE_EGL();
  ScoopRobot robot(config());
  VecF obs;
  robot.reset(0, obs);
  SimCameraConfig cfg;
  cfg.max_fps = 0;
  SimCamera camera(robot, cfg);
  camera.start();
  devices::Frame before, after;
  ASSERT_TRUE(camera.wait_frame(robot.snapshot_sequence(), before, 20000));
  // Turn left 90 degrees: the front ball leaves the view.
  Vec a = robot.to_normalised(robot.torso_pose());
  a[5] = robot.to_normalised(Vec::Constant(6, 1.5))[5];
  for (int t = 0; t < 45; ++t) robot.step(a, obs);
  ASSERT_TRUE(camera.wait_frame(robot.snapshot_sequence(), after, 20000));
  EXPECT_EQ(after.index, robot.snapshot_sequence());
  EXPECT_GT(after.index, before.index);
  EXPECT_GT(count_red(before.image, 100, 380), 200);
  EXPECT_LT(count_red(after.image, 100, 380), 20);
}

TEST(SimCamera, ReportsABadCameraNameAsFailed) {
  REQUIRE_EGL();
  ScoopRobot robot(config());
  SimCameraConfig cfg;
  cfg.camera = "no_such_camera";
  SimCamera camera(robot, cfg);
  camera.start();
  devices::Frame f;
  EXPECT_FALSE(camera.wait_frame(0, f, 20000));
  const devices::DeviceStatus s = camera.status();
  EXPECT_EQ(s.health, devices::Health::kFailed);
  EXPECT_NE(s.message.find("no_such_camera"), std::string::npos) << s.message;
}

TEST(VisualScoop, ObservationIsThe902DimensionalVisualState) {
  REQUIRE_EGL();
  VisualScoopConfig cfg;
  cfg.robot = config();
  VisualScoopEnvironment env(cfg);
  EXPECT_EQ(env.observation_dim(), 902);
  VecF s0, s1;
  env.reset(4, s0);
  ASSERT_EQ(s0.size(), 902);
  EXPECT_TRUE(s0.allFinite());
  const Vec a = env.robot().to_normalised(env.robot().target());
  env.step(a, s1);
  EXPECT_EQ(env.last_frame().index, env.robot().snapshot_sequence());
  EXPECT_EQ(s1.head(6), s0.head(6));      // same target pose
  EXPECT_NE(s1.tail(512), s0.tail(512));  // the reservoir moved on
  EXPECT_LE(s1.tail(512).cwiseAbs().maxCoeff(), 1.0f);
  // Deterministic: the same seed replays the same states.
  VecF r0, r1;
  env.reset(4, r0);
  env.step(a, r1);
  EXPECT_EQ(r0, s0);
  EXPECT_EQ(r1, s1);
}
