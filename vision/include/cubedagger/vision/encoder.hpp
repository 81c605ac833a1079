#pragma once
// Image encoders of the visual state: a camera frame in, a fixed-size feature vector out.
//
// Every encoder first resizes the frame to 518 x 518 pixels (the input size of DINOv2 ViT-S/14 in
// the paper) and returns kFeatureDim = 384 features.

#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "cubedagger/types.hpp"
#include "cubedagger/vision/colour_moments.hpp"

namespace cubedagger::vision {

constexpr int kEncoderInputSize = 518;  ///< pixels, width and height of the encoder input
constexpr int kFeatureDim = 384;        ///< features per frame (DINOv2 ViT-S/14 CLS token)

/// A frame (8-bit BGR, any size) to kFeatureDim float features. Implementations are deterministic:
/// the same frame gives the same features. Not thread-safe: use one encoder per thread.
class ImageEncoder {
 public:
  virtual ~ImageEncoder() = default;
  virtual std::string name() const = 0;
  virtual int feature_dim() const { return kFeatureDim; }
  /// Encode `frame_bgr` into `features` (resized to feature_dim()). Throws std::invalid_argument
  /// for an empty frame or one that is not 8-bit with 1, 3 or 4 channels.
  virtual void encode(const cv::Mat& frame_bgr, VecF& features) = 0;
};

/// The frame resized to kEncoderInputSize x kEncoderInputSize, 8-bit BGR (gray and BGRA frames
/// are converted). Throws std::invalid_argument as ImageEncoder::encode does.
cv::Mat to_encoder_input(const cv::Mat& frame_bgr);
/// The frame as 8-bit BGR at its own size (gray and BGRA converted); same checks.
cv::Mat to_bgr8(const cv::Mat& frame_bgr);

/// Built-in encoder that needs no weights: a multi-scale pyramid of gradient-orientation
/// histograms (HOG-like) and color histograms, pooled over spatial grids, square-root normalised
/// and projected by a fixed random Gaussian matrix to 384 dimensions. The output is scaled to a
/// root-mean-square of 1 per entry (L2 norm sqrt(384)). See docs/vision.md.
///
/// The "builtin-spatial" variant projects the same descriptor to 384 - kColourMomentDim entries
/// (the first rows of the same matrix, RMS 1 per entry) and appends the frame's colour moments
/// (colour_moments.hpp): where each hue is in the image, unprojected.
class BuiltinEncoder final : public ImageEncoder {
 public:
  enum class Variant : std::uint8_t { kPyramid, kSpatial };
  /// `projection_seed` fixes the random projection; the default is the documented one.
  explicit BuiltinEncoder(Variant variant = Variant::kPyramid,
                          std::uint64_t projection_seed = kDefaultSeed);
  std::string name() const override {
    return variant_ == Variant::kSpatial ? "builtin-spatial" : "builtin";
  }
  void encode(const cv::Mat& frame_bgr, VecF& features) override;

  /// Length of the pooled descriptor before the projection.
  static int raw_dim();
  static constexpr std::uint64_t kDefaultSeed = 0x5C00B5EEDull;

 private:
  void pool(const cv::Mat& input);

  Variant variant_;
  MatF projection_;  ///< (kFeatureDim or kFeatureDim - kColourMomentDim) x raw_dim()
  VecF raw_, projected_;
  cv::Mat small_, gray_, gx_, gy_, hsv_;
};

/// An ONNX image encoder run by OpenCV's dnn module, e.g. DINOv2 ViT-S/14 exported as described
/// in docs/vision.md: input 1x3x518x518 RGB scaled to [0, 1] and normalised with the ImageNet mean
/// and standard deviation, output the 384 entries of the CLS token.
class OnnxEncoder final : public ImageEncoder {
 public:
  /// Loads `path` and runs it once on a blank input to check it. Throws std::runtime_error naming
  /// the file, the problem and the fix when the file is missing, is not a readable ONNX model,
  /// fails to run on a 1x3x518x518 input, or does not produce exactly 384 outputs.
  explicit OnnxEncoder(const std::string& path);
  ~OnnxEncoder() override;
  std::string name() const override;
  void encode(const cv::Mat& frame_bgr, VecF& features) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// "builtin" gives a BuiltinEncoder, "builtin-spatial" its spatial variant; any other spec is a
/// path to an ONNX file (OnnxEncoder).
std::unique_ptr<ImageEncoder> make_encoder(const std::string& spec);

}  // namespace cubedagger::vision
