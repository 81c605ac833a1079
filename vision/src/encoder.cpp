#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "cubedagger/vision/encoder.hpp"

namespace cubedagger::vision {

cv::Mat to_bgr8(const cv::Mat& frame_bgr) {
  if (frame_bgr.empty()) {
    throw std::invalid_argument(
        "image encoder: the frame is empty; check that the camera delivers frames");
  }
  if (frame_bgr.depth() != CV_8U ||
      (frame_bgr.channels() != 1 && frame_bgr.channels() != 3 && frame_bgr.channels() != 4)) {
    throw std::invalid_argument("image encoder: the frame must be 8-bit gray, BGR or BGRA, got " +
                                std::to_string(frame_bgr.channels()) + " channels of depth " +
                                std::to_string(frame_bgr.depth()));
  }
  cv::Mat bgr;
  if (frame_bgr.channels() == 1) {
    cv::cvtColor(frame_bgr, bgr, cv::COLOR_GRAY2BGR);
  } else if (frame_bgr.channels() == 4) {
    cv::cvtColor(frame_bgr, bgr, cv::COLOR_BGRA2BGR);
  } else {
    bgr = frame_bgr;
  }
  return bgr;
}

cv::Mat to_encoder_input(const cv::Mat& frame_bgr) {
  const cv::Mat bgr = to_bgr8(frame_bgr);
  if (bgr.cols == kEncoderInputSize && bgr.rows == kEncoderInputSize) return bgr;
  cv::Mat out;
  // Area interpolation when shrinking (anti-aliased), linear when enlarging.
  const bool shrink = bgr.cols > kEncoderInputSize || bgr.rows > kEncoderInputSize;
  cv::resize(bgr, out, cv::Size(kEncoderInputSize, kEncoderInputSize), 0, 0,
             shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

std::unique_ptr<ImageEncoder> make_encoder(const std::string& spec) {
  if (spec == "builtin") return std::make_unique<BuiltinEncoder>();
  if (spec == "builtin-spatial")
    return std::make_unique<BuiltinEncoder>(BuiltinEncoder::Variant::kSpatial);
  return std::make_unique<OnnxEncoder>(spec);
}

}  // namespace cubedagger::vision
