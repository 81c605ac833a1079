// The built-in encoder: pooled gradient-orientation and color histograms over a spatial pyramid,
// projected to 384 dimensions by a fixed random matrix. Layout of the raw descriptor:
//   gradients: 9 orientation bins x (1 + 4 + 16 + 64) cells of the 1/2/4/8 grids       = 765
//   color:     (8 hue bins weighted by saturation + 4 saturation + 4 value) x 21 cells = 336
//   layout:    mean B, G, R of each cell of the 8 x 8 grid                             = 192
// The spatial variant appends the colour moments of the 128 x 128 image (colour_moments.hpp).
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "cubedagger/random.hpp"
#include "cubedagger/vision/colour_moments.hpp"
#include "cubedagger/vision/encoder.hpp"

namespace cubedagger::vision {
namespace {

constexpr int kWork = 128;  // pixels: the 518 x 518 input is pooled on a 128 x 128 image
constexpr int kOrientBins = 9;
constexpr int kGradCells = 1 + 4 + 16 + 64;
constexpr int kColorBins = 16;
constexpr int kColorCells = 1 + 4 + 16;
constexpr int kLayoutGrid = 8;
constexpr int kGradDim = kOrientBins * kGradCells;
constexpr int kColorDim = kColorBins * kColorCells;
constexpr int kLayoutDim = 3 * kLayoutGrid * kLayoutGrid;
constexpr int kRawDim = kGradDim + kColorDim + kLayoutDim;
constexpr float kPi = 3.14159265358979f;
// Sobel magnitudes (8-bit gray, 3 x 3 kernel) below this are sensor noise and do not vote; a cell
// needs on average kGradFloor of voted magnitude per pixel to reach a full histogram.
constexpr float kGradNoise = 24.0f;
constexpr float kGradFloor = 16.0f;

// First cell of each pyramid level and its grid size.
constexpr std::array<int, 4> kLevelGrid{1, 2, 4, 8};
constexpr std::array<int, 4> kLevelOffset{0, 1, 5, 21};

// Centre a block of histograms and scale it to unit L2 norm (a constant block becomes zero).
void centre_and_normalise(float* v, int n) {
  double mean = 0;
  for (int i = 0; i < n; ++i) mean += v[i];
  mean /= n;
  double sq = 0;
  for (int i = 0; i < n; ++i) {
    v[i] = float(v[i] - mean);
    sq += double(v[i]) * v[i];
  }
  const float inv = sq > 1e-20 ? float(1.0 / std::sqrt(sq)) : 0.0f;
  for (int i = 0; i < n; ++i) v[i] *= inv;
}

// L1-normalise each histogram of `bins` entries, then take the square root (Hellinger map).
// `floor` per cell keeps nearly empty cells (flat image regions) near zero instead of blowing
// their few votes up to a full histogram.
void sqrt_normalise_cells(float* v, int cells, int bins, const float* floor_per_cell) {
  for (int c = 0; c < cells; ++c) {
    float* h = v + c * bins;
    float sum = 0;
    for (int b = 0; b < bins; ++b) sum += h[b];
    sum = std::max(sum, floor_per_cell ? floor_per_cell[c] : 0.0f);
    const float inv = sum > 1e-12f ? 1.0f / sum : 0.0f;
    for (int b = 0; b < bins; ++b) h[b] = std::sqrt(h[b] * inv);
  }
}

}  // namespace

int BuiltinEncoder::raw_dim() { return kRawDim; }

BuiltinEncoder::BuiltinEncoder(Variant variant, std::uint64_t projection_seed)
    : variant_(variant),
      projection_(variant == Variant::kSpatial ? kFeatureDim - kColourMomentDim : kFeatureDim,
                  kRawDim),
      raw_(kRawDim) {
  Rng rng(projection_seed);
  const double scale = 1.0 / std::sqrt(double(kRawDim));
  for (int r = 0; r < projection_.rows(); ++r) {
    for (int c = 0; c < kRawDim; ++c) projection_(r, c) = float(rng.normal() * scale);
  }
}

void BuiltinEncoder::encode(const cv::Mat& frame_bgr, VecF& features) {
  pool(to_encoder_input(frame_bgr));
  projected_.noalias() = projection_ * raw_;
  const float norm = projected_.norm();
  if (norm > 1e-12f) projected_ *= std::sqrt(float(projected_.size())) / norm;
  features.resize(kFeatureDim);
  features.head(projected_.size()) = projected_;
  if (variant_ == Variant::kSpatial)
    colour_moments(hsv_, features.data() + (kFeatureDim - kColourMomentDim));
}

// The descriptor of the header comment into raw_; leaves the 128 x 128 HSV image in hsv_.
void BuiltinEncoder::pool(const cv::Mat& input) {
  cv::resize(input, small_, cv::Size(kWork, kWork), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small_, gray_, cv::COLOR_BGR2GRAY);
  cv::Sobel(gray_, gx_, CV_32F, 1, 0, 3);
  cv::Sobel(gray_, gy_, CV_32F, 0, 1, 3);
  cv::cvtColor(small_, hsv_, cv::COLOR_BGR2HSV);

  raw_.setZero();
  float* grad = raw_.data();
  float* color = grad + kGradDim;
  float* layout = color + kColorDim;
  const int cell8 = kWork / 8;
  for (int y = 0; y < kWork; ++y) {
    const float* px = gx_.ptr<float>(y);
    const float* py = gy_.ptr<float>(y);
    const cv::Vec3b* ph = hsv_.ptr<cv::Vec3b>(y);
    const cv::Vec3b* pb = small_.ptr<cv::Vec3b>(y);
    const int cy8 = y / cell8;
    for (int x = 0; x < kWork; ++x) {
      const int cx8 = x / cell8;
      // Gradient magnitude voted into the two nearest of 9 unsigned orientation bins.
      const float mag = std::max(0.0f, std::sqrt(px[x] * px[x] + py[x] * py[x]) - kGradNoise);
      float angle = std::atan2(py[x], px[x]);
      if (angle < 0) angle += kPi;
      float pos = angle / kPi * kOrientBins - 0.5f;
      if (pos < 0) pos += kOrientBins;
      const int b0 = int(pos) % kOrientBins;
      const int b1 = (b0 + 1) % kOrientBins;
      const float w1 = pos - std::floor(pos);
      // Color: hue (OpenCV's 0..179) weighted by saturation, then saturation and value bins.
      // Squared so that grayish pixels, whose hue is mostly noise, weigh little.
      const float sat = float(ph[x][1] * ph[x][1]) * (1.0f / (255.0f * 255.0f));
      const int hue_bin = std::min(7, ph[x][0] * 8 / 180);
      const int sat_bin = std::min(3, ph[x][1] / 64);
      const int val_bin = std::min(3, ph[x][2] / 64);
      for (int level = 0; level < 4; ++level) {
        const int g = kLevelGrid[level];
        const int cell = kLevelOffset[level] + (cy8 * g / 8) * g + (cx8 * g / 8);
        grad[cell * kOrientBins + b0] += mag * (1.0f - w1);
        grad[cell * kOrientBins + b1] += mag * w1;
        if (level < 3) {
          float* h = color + cell * kColorBins;
          h[hue_bin] += sat;
          h[8 + sat_bin] += 1.0f;
          h[12 + val_bin] += 1.0f;
        }
      }
      float* m = layout + 3 * (cy8 * kLayoutGrid + cx8);
      m[0] += pb[x][0];
      m[1] += pb[x][1];
      m[2] += pb[x][2];
    }
  }
  std::array<float, kGradCells> grad_floor{};
  for (int level = 0; level < 4; ++level) {
    const int g = kLevelGrid[level];
    const float pixels = float(kWork * kWork) / float(g * g);
    for (int c = 0; c < g * g; ++c) grad_floor[kLevelOffset[level] + c] = kGradFloor * pixels;
  }
  sqrt_normalise_cells(grad, kGradCells, kOrientBins, grad_floor.data());
  sqrt_normalise_cells(color, kColorCells, kColorBins, nullptr);
  const float mean_scale = 1.0f / (255.0f * float(cell8 * cell8));
  for (int i = 0; i < kLayoutDim; ++i) layout[i] *= mean_scale;
  // Each family weighs the same: centred, unit norm.
  centre_and_normalise(grad, kGradDim);
  centre_and_normalise(color, kColorDim);
  centre_and_normalise(layout, kLayoutDim);
}

}  // namespace cubedagger::vision
