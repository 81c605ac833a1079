#include <chrono>
#include <stdexcept>
#include <string>

#include "cubedagger/vision/visual_state.hpp"

namespace cubedagger::vision {
namespace {

EchoStateConfig checked(const ImageEncoder* encoder, const EchoStateConfig& esn) {
  if (encoder == nullptr) throw std::invalid_argument("visual state: no image encoder given");
  if (encoder->feature_dim() != kFeatureDim) {
    throw std::invalid_argument("visual state: encoder '" + encoder->name() + "' gives " +
                                std::to_string(encoder->feature_dim()) + " features, expected " +
                                std::to_string(kFeatureDim));
  }
  if (esn.neurons != kReservoirDim || esn.input_dim != kPoseDim + kFeatureDim ||
      esn.pose_dims != kPoseDim) {
    throw std::invalid_argument(
        "visual state: the echo-state network must have 512 neurons, input_dim 390 and "
        "pose_dims 6 (got " +
        std::to_string(esn.neurons) + ", " + std::to_string(esn.input_dim) + ", " +
        std::to_string(esn.pose_dims) + ")");
  }
  return esn;
}

}  // namespace

VisualStatePipeline::VisualStatePipeline(std::unique_ptr<ImageEncoder> encoder, EchoStateConfig esn)
    : encoder_(std::move(encoder)),
      esn_(checked(encoder_.get(), esn)),
      features_(kFeatureDim),
      input_(kPoseDim + kFeatureDim) {}

void VisualStatePipeline::reset() { esn_.reset(); }

double VisualStatePipeline::update(const cv::Mat& frame_bgr, const VecF& pose, VecF& state,
                                   bool zero_features, const VecF* replacement) {
  if (pose.size() != kPoseDim) {
    throw std::invalid_argument("visual state: pose has " + std::to_string(pose.size()) +
                                " entries, expected 6 (x, y, z, roll, pitch, yaw)");
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (replacement != nullptr && replacement->size() != kFeatureDim)
    throw std::invalid_argument("visual state: replacement features have " +
                                std::to_string(replacement->size()) + " entries, expected " +
                                std::to_string(kFeatureDim));
  if (zero_features) {
    features_.setZero();
  } else if (replacement != nullptr) {
    features_ = *replacement;
  } else {
    encoder_->encode(frame_bgr, features_);
  }
  const auto t1 = std::chrono::steady_clock::now();
  input_.head(kPoseDim) = pose;
  input_.tail(kFeatureDim) = features_;
  const VecF& reservoir = esn_.update(input_);
  state.resize(kVisualStateDim);
  state.head(kPoseDim) = pose;
  state.segment(kPoseDim, kFeatureDim) = features_;
  state.tail(kReservoirDim) = reservoir;
  return std::chrono::duration<double, std::micro>(t1 - t0).count();
}

}  // namespace cubedagger::vision
