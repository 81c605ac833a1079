#include "cubedagger/scoop/visual_scoop.hpp"

#include <chrono>
#include <stdexcept>

namespace cubedagger::scoop {

VisualScoopEnvironment::VisualScoopEnvironment(VisualScoopConfig config)
    : config_(config),
      robot_(config.robot),
      pipeline_(vision::make_encoder(config.encoder), config.reservoir),
      frame_timeout_ms_(config.frame_timeout_ms) {
  SimCameraConfig cam;
  cam.max_fps = 0;  // one frame per step, as fast as the renderer goes
  cam.width = config.camera_width;
  cam.height = config.camera_height;
  camera_ = std::make_unique<SimCamera>(robot_, cam);
  camera_->start();
  devices::Frame first;
  if (!camera_->wait_frame(robot_.snapshot_sequence(), first, frame_timeout_ms_)) {
    const devices::DeviceStatus s = camera_->status();
    camera_->stop();
    throw std::runtime_error("scoop-visual: the onboard camera gives no frame: " + s.message);
  }
}

VisualScoopEnvironment::~VisualScoopEnvironment() { camera_->stop(); }

void VisualScoopEnvironment::observe(const VecF& target_pose, VecF& observation) {
  VecF pose = target_pose;
  if (config_.pose == PoseSource::kMeasured)
    pose = robot_.to_normalised(robot_.torso_pose()).cast<float>();
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t wanted = robot_.snapshot_sequence();
  if (!camera_->wait_frame(wanted, frame_, frame_timeout_ms_)) {
    throw std::runtime_error(
        "scoop-visual: no camera frame for step " + std::to_string(robot_.step_index()) +
        " within " + std::to_string(frame_timeout_ms_) + " ms: " + camera_->status().message);
  }
  frame_wait_us_ =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  const VecF* replacement = feature_source_ ? feature_source_(robot_.step_index()) : nullptr;
  encode_us_ = pipeline_.update(frame_.image, pose, observation, config_.blind, replacement);
  if (config_.with_ball_positions) {
    const PrivilegedObservation p = robot_.privileged();
    observation.conservativeResize(observation_dim());
    for (int b = 0; b < kBalls; ++b)
      observation.segment(vision::kVisualStateDim + 3 * b, 3) =
          p.ball_position[std::size_t(b)].cast<float>();
  }
}

void VisualScoopEnvironment::reset(std::uint64_t seed, VecF& observation) {
  VecF pose;
  robot_.reset(seed, pose);
  pipeline_.reset();
  observe(pose, observation);
}

Environment::StepResult VisualScoopEnvironment::step(const Vec& action, VecF& observation) {
  VecF pose;
  const StepResult r = robot_.step(action, pose);
  observe(pose, observation);
  return r;
}

}  // namespace cubedagger::scoop
