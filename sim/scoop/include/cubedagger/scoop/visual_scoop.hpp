#pragma once
// The scooping robot with the paper's real-robot learning state: every step renders the onboard
// camera, encodes the frame and feeds the echo-state network, so the observation is the
// 902-entry visual state [pose (6), features (384), reservoir (512)].

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "cubedagger/environment.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "cubedagger/vision/visual_state.hpp"

namespace cubedagger::scoop {

/// Which 6-D pose enters the learning state.
enum class PoseSource : std::uint8_t {
  /// The commanded target pose (the robot's observation()): the previous action itself, so a
  /// policy can copy it and stand still (docs/learning.md).
  kTarget = 0,
  /// The measured torso pose, normalised like the action.
  kMeasured = 1,
};

struct VisualScoopConfig {
  ScoopConfig robot;
  std::string encoder = "builtin";  ///< "builtin" or a path to an ONNX export (docs/vision.md)
  vision::EchoStateConfig reservoir;
  /// Longest wait for the frame of a step (and for the first frame, which includes making the GL
  /// context: on a loaded machine with llvmpipe that took more than 10 s).
  int frame_timeout_ms = 60000;
  PoseSource pose = PoseSource::kTarget;
  /// Rendered frame size, pixels. The paper's camera gives 640 x 480; the built-in encoder pools
  /// every frame to 128 x 128, so 160 x 120 (same 4:3 field of view) loses little of what it sees
  /// and renders several times faster.
  int camera_width = 640;
  int camera_height = 480;
  /// Zero the 384 image features before they reach the state and the reservoir (a control: a
  /// policy that still scoops without them replays a memorised path).
  bool blind = false;
  /// Append the three balls' positions in the world (9 floats, as the privileged state holds
  /// them) after the 902 entries: a rung of the learning ladder between the privileged and the
  /// visual state, not a state a real robot has.
  bool with_ball_positions = false;
};

/// Steps the robot, waits for the camera frame of that very step (rendered on the camera's own
/// thread), and builds the visual state. Deterministic for a given seed and encoder.
/// The scripted expert of this environment is ScoopExpert(robot()).
class VisualScoopEnvironment final : public Environment {
 public:
  /// Throws std::runtime_error when the model or the encoder cannot be loaded, or the camera
  /// cannot render (the message of the camera's status says why and how to fix it).
  explicit VisualScoopEnvironment(VisualScoopConfig config = {});
  ~VisualScoopEnvironment() override;

  std::string name() const override { return "scoop-visual"; }
  int observation_dim() const override {
    return vision::kVisualStateDim + (config_.with_ball_positions ? 3 * kBalls : 0);
  }
  int action_dim() const override { return kPoseDim; }
  double control_period_s() const override { return robot_.control_period_s(); }
  int episode_steps() const override { return robot_.episode_steps(); }

  void reset(std::uint64_t seed, VecF& observation) override;
  StepResult step(const Vec& action, VecF& observation) override;
  bool action_is_target() const override { return robot_.action_is_target(); }
  void hold_action(Vec& action) const override { robot_.hold_action(action); }

  /// Zero the image features from the next observation on (VisualScoopConfig::blind).
  void set_blind(bool blind) { config_.blind = blind; }
  /// From the next observation on, the image features of each step come from `source` (given
  /// the step index, 0 at reset; it returns 384 features or null for the frame's own) instead
  /// of the frame, in the state and in the reservoir's input: a control with in-distribution
  /// features that do not belong to the scene. An empty function restores the frame's.
  void set_feature_source(std::function<const VecF*(std::int64_t step)> source) {
    feature_source_ = std::move(source);
  }
  ScoopRobot& robot() { return robot_; }
  const ScoopRobot& robot() const { return robot_; }
  const SimCamera& camera() const { return *camera_; }
  /// The frame the last observation was built from.
  const devices::Frame& last_frame() const { return frame_; }
  /// Costs of the last step: waiting for the frame and encoding it, microseconds.
  double last_frame_wait_us() const { return frame_wait_us_; }
  double last_encode_us() const { return encode_us_; }

 private:
  void observe(const VecF& target_pose, VecF& observation);

  VisualScoopConfig config_;
  ScoopRobot robot_;
  std::unique_ptr<SimCamera> camera_;
  vision::VisualStatePipeline pipeline_;
  int frame_timeout_ms_;
  devices::Frame frame_;
  double frame_wait_us_ = 0, encode_us_ = 0;
  std::function<const VecF*(std::int64_t)> feature_source_;
};

}  // namespace cubedagger::scoop
