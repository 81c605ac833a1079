#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cubedagger/vision/encoder.hpp"

namespace cv_ = cubedagger::vision;
using cubedagger::VecF;

namespace {

const std::string kOnnxDir = CUBEDAGGER_VISION_ONNX_DIR;

// The test pattern of make_tiny_onnx.py: B = x mod 256, G = y mod 256, R = (x + 2y) mod 256.
cv::Mat pattern(int w = 518, int h = 518) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(x % 256), uchar(y % 256), uchar((x + 2 * y) % 256));
    }
  }
  return m;
}

// A synthetic camera-like scene: floor, a colored ball and a bar.
cv::Mat scene(int ball_x, cv::Scalar ball_color) {
  cv::Mat m(480, 640, CV_8UC3, cv::Scalar(90, 110, 120));
  cv::rectangle(m, cv::Rect(0, 300, 640, 180), cv::Scalar(60, 80, 60), cv::FILLED);
  cv::circle(m, cv::Point(ball_x, 280), 40, ball_color, cv::FILLED);
  cv::rectangle(m, cv::Rect(100, 420, 440, 30), cv::Scalar(30, 140, 230), cv::FILLED);
  return m;
}

float cosine(const VecF& a, const VecF& b) { return a.dot(b) / (a.norm() * b.norm()); }

void expect_refused(const std::string& path, const std::string& problem) {
  try {
    cv_::OnnxEncoder encoder(path);
    FAIL() << "loading " << path << " should have been refused";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(problem), std::string::npos) << msg;
    EXPECT_NE(msg.find("docs/vision.md"), std::string::npos) << msg;  // the fix
  }
}

#define REQUIRE_ONNX_MODELS()                                      \
  if (kOnnxDir.empty())                                            \
  GTEST_SKIP() << "python3-onnx was not found at configure time: " \
                  "install it (apt-get install python3-onnx)"

}  // namespace

TEST(EncoderInput, ResizesAnyFrameTo518) {
  for (const cv::Mat& f : {pattern(640, 480), pattern(100, 80), pattern(518, 518)}) {
    const cv::Mat in = cv_::to_encoder_input(f);
    EXPECT_EQ(in.cols, 518);
    EXPECT_EQ(in.rows, 518);
    EXPECT_EQ(in.type(), CV_8UC3);
  }
  cv::Mat gray(480, 640, CV_8UC1, cv::Scalar(7));
  EXPECT_EQ(cv_::to_encoder_input(gray).type(), CV_8UC3);
}

TEST(EncoderInput, RefusesEmptyAndNon8BitFrames) {
  EXPECT_THROW(cv_::to_encoder_input(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(cv_::to_encoder_input(cv::Mat(10, 10, CV_32FC3)), std::invalid_argument);
  EXPECT_THROW(cv_::to_encoder_input(cv::Mat(10, 10, CV_8UC2)), std::invalid_argument);
}

TEST(BuiltinEncoder, Gives384FiniteFeaturesOfUnitRms) {
  cv_::BuiltinEncoder enc;
  VecF f;
  enc.encode(scene(320, cv::Scalar(0, 0, 255)), f);
  ASSERT_EQ(f.size(), 384);
  EXPECT_TRUE(f.allFinite());
  EXPECT_NEAR(f.norm(), std::sqrt(384.0f), 1e-3);
  EXPECT_EQ(enc.feature_dim(), 384);
  EXPECT_GT(cv_::BuiltinEncoder::raw_dim(), 384);
}

TEST(BuiltinEncoder, IsDeterministicAcrossCallsAndInstances) {
  cv_::BuiltinEncoder a, b;
  VecF fa1, fa2, fb;
  const cv::Mat img = scene(200, cv::Scalar(255, 0, 0));
  a.encode(img, fa1);
  a.encode(scene(500, cv::Scalar(0, 255, 0)), fa2);  // state from another frame must not leak
  a.encode(img, fa2);
  b.encode(img, fb);
  EXPECT_EQ(fa1, fa2);
  EXPECT_EQ(fa1, fb);
  cv_::BuiltinEncoder other_seed(cv_::BuiltinEncoder::Variant::kPyramid, 12345);
  VecF fc;
  other_seed.encode(img, fc);
  EXPECT_NE(fa1, fc);
}

TEST(BuiltinEncoder, SeparatesDifferentScenesAndToleratesNoise) {
  cv_::BuiltinEncoder enc;
  VecF base, noisy, moved, recolored;
  const cv::Mat img = scene(200, cv::Scalar(0, 0, 255));
  enc.encode(img, base);
  cv::Mat noise(img.size(), CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(4));
  cv::Mat img_noisy;
  cv::add(img, noise, img_noisy);
  enc.encode(img_noisy, noisy);
  enc.encode(scene(480, cv::Scalar(0, 0, 255)), moved);
  enc.encode(scene(200, cv::Scalar(255, 0, 0)), recolored);
  const float c_noise = cosine(base, noisy);
  EXPECT_GT(c_noise, 0.9f);
  EXPECT_LT(cosine(base, moved), c_noise);
  EXPECT_LT(cosine(base, recolored), c_noise);
  EXPECT_LT(cosine(base, moved), 0.99f);
}

TEST(BuiltinEncoder, AcceptsGrayAndBgraFrames) {
  cv_::BuiltinEncoder enc;
  VecF f;
  cv::Mat gray, bgra;
  cv::cvtColor(scene(300, cv::Scalar(0, 0, 255)), gray, cv::COLOR_BGR2GRAY);
  enc.encode(gray, f);
  EXPECT_EQ(f.size(), 384);
  cv::cvtColor(scene(300, cv::Scalar(0, 0, 255)), bgra, cv::COLOR_BGR2BGRA);
  VecF f_bgra, f_bgr;
  enc.encode(bgra, f_bgra);
  enc.encode(scene(300, cv::Scalar(0, 0, 255)), f_bgr);
  EXPECT_EQ(f_bgra, f_bgr);
  EXPECT_THROW(enc.encode(cv::Mat(), f), std::invalid_argument);
}

TEST(MakeEncoder, BuiltinByName) {
  auto enc = cv_::make_encoder("builtin");
  EXPECT_EQ(enc->name(), "builtin");
  EXPECT_EQ(cv_::make_encoder("builtin-spatial")->name(), "builtin-spatial");
}

// The spatial variant: the pyramid's projection, RMS 1, then the colour moments.
constexpr int kProjected = 384 - cv_::kColourMomentDim;

// The moments of the hue bin that holds most of the frame's chroma (the one ball of scene()).
const float* strongest_bin(const VecF& f) {
  const float* m = f.data() + kProjected;
  int best = 0;
  for (int b = 1; b < cv_::kHueBins; ++b)
    if (m[b * cv_::kMomentsPerBin] > m[best * cv_::kMomentsPerBin]) best = b;
  return m + best * cv_::kMomentsPerBin;
}

TEST(SpatialEncoder, KeepsThePyramidsProjectionAndAppendsTheColourMoments) {
  cv_::BuiltinEncoder pyramid, spatial(cv_::BuiltinEncoder::Variant::kSpatial);
  VecF p, s;
  const cv::Mat img = scene(320, cv::Scalar(0, 0, 255));
  pyramid.encode(img, p);
  spatial.encode(img, s);
  ASSERT_EQ(s.size(), 384);
  EXPECT_TRUE(s.allFinite());
  EXPECT_NEAR(s.head(kProjected).norm(), std::sqrt(float(kProjected)), 1e-3);
  // The same rows of the same matrix: the projected part points where the pyramid's head does.
  EXPECT_GT(cosine(s.head(kProjected), p.head(kProjected)), 0.999f);
  VecF again;
  spatial.encode(scene(500, cv::Scalar(0, 255, 0)), again);
  spatial.encode(img, again);
  EXPECT_EQ(s, again);
}

TEST(SpatialEncoder, TheCentroidFollowsABallAcrossTheImage) {
  // A saturated disk on a gray floor: its hue bin's centroid x moves with the disk, in the
  // image's units ([-2, 2] across the width), and its y stays.
  cv_::BuiltinEncoder enc(cv_::BuiltinEncoder::Variant::kSpatial);
  float previous_x = -3;
  for (const int x : {100, 250, 400, 550}) {
    cv::Mat img(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
    cv::circle(img, cv::Point(x, 120), 30, cv::Scalar(20, 200, 40), cv::FILLED);
    VecF f;
    enc.encode(img, f);
    const float* m = strongest_bin(f);
    const float expected_x = 2.0f * (float(x) / 320.0f - 1.0f);
    EXPECT_NEAR(m[1], expected_x, 0.1f) << "disk at x = " << x;
    EXPECT_NEAR(m[2], 2.0f * (120.0f / 240.0f - 1.0f), 0.1f);
    EXPECT_GT(m[1], previous_x);
    previous_x = m[1];
    EXPECT_GT(m[0], -1.5f);  // present: above an empty bin's -2
  }
}

TEST(SpatialEncoder, AGrayFrameHasEmptyBinsAtTheCentre) {
  cv_::BuiltinEncoder enc(cv_::BuiltinEncoder::Variant::kSpatial);
  VecF f;
  enc.encode(cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90)), f);
  ASSERT_TRUE(f.allFinite());
  for (int b = 0; b < cv_::kHueBins; ++b) {
    const float* m = f.data() + kProjected + b * cv_::kMomentsPerBin;
    EXPECT_NEAR(m[0], -2.0f, 1e-4) << "bin " << b;
    for (int k = 1; k < cv_::kMomentsPerBin; ++k) EXPECT_EQ(m[k], 0.0f) << "bin " << b;
  }
  enc.encode(cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)), f);
  EXPECT_TRUE(f.allFinite());  // black: no chroma, no gradient
}

TEST(OnnxEncoder, RefusesAMissingFile) {
  expect_refused("/nonexistent/dinov2_vits14.onnx", "does not exist");
  EXPECT_THROW(cv_::make_encoder("/nonexistent/dinov2_vits14.onnx"), std::runtime_error);
}

TEST(OnnxEncoder, RefusesADirectoryAndAnEmptyFile) {
  expect_refused(std::filesystem::temp_directory_path().string(), "not a regular file");
  const std::string empty =
      (std::filesystem::temp_directory_path() / "cubedagger_empty_encoder.onnx").string();
  { std::ofstream(empty, std::ios::trunc); }
  expect_refused(empty, "empty");
  std::filesystem::remove(empty);
}

TEST(OnnxEncoder, RefusesAGarbageFile) {
  REQUIRE_ONNX_MODELS();
  expect_refused(kOnnxDir + "/garbage.onnx", "cannot read it as an ONNX model");
}

TEST(OnnxEncoder, RefusesAModelWithTheWrongOutputSize) {
  REQUIRE_ONNX_MODELS();
  expect_refused(kOnnxDir + "/wrong_output.onnx", "outputs 100 values");
}

TEST(OnnxEncoder, TinyModelRunsAndMatchesTheNumpyReference) {
  REQUIRE_ONNX_MODELS();
  cv_::OnnxEncoder enc(kOnnxDir + "/tiny_encoder.onnx");
  EXPECT_NE(enc.name().find("tiny_encoder.onnx"), std::string::npos);
  VecF f, again;
  enc.encode(pattern(), f);
  ASSERT_EQ(f.size(), 384);
  enc.encode(pattern(), again);
  EXPECT_EQ(f, again);

  std::ifstream in(kOnnxDir + "/tiny_expected.txt");
  std::vector<double> expected;
  for (double v; in >> v;) expected.push_back(v);
  ASSERT_EQ(expected.size(), 384u);
  double max_err = 0;
  for (int i = 0; i < 384; ++i) max_err = std::max(max_err, std::abs(f[i] - expected[i]));
  // float32 inference against a float64 reference.
  EXPECT_LT(max_err, 1e-3) << "preprocessing (RGB order, ImageNet mean/std) or layout differs";

  // Any frame size goes through the 518 x 518 resize.
  VecF g;
  enc.encode(pattern(640, 480), g);
  EXPECT_EQ(g.size(), 384);
  EXPECT_TRUE(g.allFinite());
}
