#pragma once
// The real-robot learning state of the paper: s = [pose (6), image features (384), echo-state
// reservoir (512)], 902 floats, built from a camera frame and the robot's 6-D pose.

#include <memory>

#include <opencv2/core.hpp>

#include "cubedagger/types.hpp"
#include "cubedagger/vision/echo_state.hpp"
#include "cubedagger/vision/encoder.hpp"

namespace cubedagger::vision {

constexpr int kPoseDim = 6;
constexpr int kReservoirDim = 512;
constexpr int kVisualStateDim = kPoseDim + kFeatureDim + kReservoirDim;  ///< 902

/// Encoder + echo-state network. The reservoir is fed [pose, features] at every frame.
/// Not thread-safe: call update() from one thread (the encoder may take tens of milliseconds,
/// so run it beside the control loop, not inside it).
class VisualStatePipeline {
 public:
  /// Takes the encoder (feature_dim() must be 384) and the reservoir configuration (neurons must
  /// be 512, input_dim 390). Throws std::invalid_argument naming the mismatch.
  explicit VisualStatePipeline(std::unique_ptr<ImageEncoder> encoder, EchoStateConfig esn = {});

  /// Start of an episode: the reservoir returns to zero.
  void reset();
  /// Encode `frame_bgr` (8-bit BGR, any size), feed the reservoir and write the 902-entry state.
  /// `pose` is the robot's normalised 6-D pose. Returns the encoder's time in microseconds.
  /// With `zero_features` the frame is not encoded and the 384 features are zero, in the state
  /// and in the reservoir's input (a control without vision). With `replacement` (384 entries,
  /// std::invalid_argument otherwise) the frame is not encoded and these features take its place,
  /// in the state and in the reservoir's input (a control with features from another frame).
  double update(const cv::Mat& frame_bgr, const VecF& pose, VecF& state, bool zero_features = false,
                const VecF* replacement = nullptr);

  const ImageEncoder& encoder() const { return *encoder_; }
  const EchoStateNetwork& reservoir() const { return esn_; }
  static constexpr int state_dim() { return kVisualStateDim; }

 private:
  std::unique_ptr<ImageEncoder> encoder_;
  EchoStateNetwork esn_;
  VecF features_, input_;
};

}  // namespace cubedagger::vision
