#include "cubedagger/vision/colour_moments.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace cubedagger::vision {
namespace {

// A bin's mass below this many fully saturated pixels pulls its centroid toward the centre, so
// that the few noisy pixels of an absent colour do not place it anywhere.
constexpr double kPriorPixels = 2.0;
constexpr double kHueBinWidth = 180.0 / kHueBins;  // OpenCV hue units (2 degrees each)
constexpr double kScale = 2.0;                     // centroid and spread in [-2, 2]

struct BinSums {
  double w = 0, x = 0, y = 0, xx = 0, yy = 0;
};

// The bin's five moments from its sums over `pixels` pixels.
void bin_moments(const BinSums& s, double pixels, float* out) {
  const double denom = s.w + kPriorPixels;
  const double mx = s.x / denom, my = s.y / denom;
  out[0] = float(std::log10(s.w / pixels + 1e-4) + 2.0);
  out[1] = float(kScale * mx);
  out[2] = float(kScale * my);
  out[3] = float(kScale * std::sqrt(std::max(0.0, s.xx / denom - mx * mx)));
  out[4] = float(kScale * std::sqrt(std::max(0.0, s.yy / denom - my * my)));
}

}  // namespace

void colour_moments(const cv::Mat& hsv, float* out) {
  std::array<BinSums, kHueBins> bins{};
  const double half_w = 0.5 * hsv.cols, half_h = 0.5 * hsv.rows;
  for (int r = 0; r < hsv.rows; ++r) {
    const cv::Vec3b* p = hsv.ptr<cv::Vec3b>(r);
    const double y = (r + 0.5) / half_h - 1.0;
    for (int c = 0; c < hsv.cols; ++c) {
      // chroma = max - min = S * V / 255 in OpenCV's HSV.
      const double chroma = double(p[c][1]) * double(p[c][2]) * (1.0 / (255.0 * 255.0));
      const double w = chroma * chroma;
      if (w <= 0) continue;
      const double x = (c + 0.5) / half_w - 1.0;
      const double pos = double(p[c][0]) / kHueBinWidth - 0.5;
      const double lower = std::floor(pos);
      const double w1 = pos - lower;
      const int b0 = (int(lower) + kHueBins) % kHueBins, b1 = (b0 + 1) % kHueBins;
      for (const auto& [b, share] : {std::pair{b0, 1.0 - w1}, std::pair{b1, w1}}) {
        BinSums& s = bins[std::size_t(b)];
        const double ws = w * share;
        s.w += ws;
        s.x += ws * x;
        s.y += ws * y;
        s.xx += ws * x * x;
        s.yy += ws * y * y;
      }
    }
  }
  const double pixels = double(hsv.rows) * hsv.cols;
  for (int b = 0; b < kHueBins; ++b)
    bin_moments(bins[std::size_t(b)], pixels, out + b * kMomentsPerBin);
}

}  // namespace cubedagger::vision
