#include "cubedagger/session/camera_visual_state.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace cubedagger::session {

CameraVisualState::CameraVisualState(std::shared_ptr<devices::Camera> camera,
                                     std::unique_ptr<vision::VisualStatePipeline> pipeline)
    : camera_(std::move(camera)), pipeline_(std::move(pipeline)) {
  if (!camera_) throw std::invalid_argument("camera visual state: no camera given");
  if (!pipeline_) throw std::invalid_argument("camera visual state: no vision pipeline given");
}

CameraVisualState::~CameraVisualState() { stop(); }

void CameraVisualState::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void CameraVisualState::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void CameraVisualState::reset() { generation_.fetch_add(1); }

void CameraVisualState::set_max_frame_age_s(double seconds) {
  if (!(seconds >= 0) || !std::isfinite(seconds))
    throw std::invalid_argument(
        "the camera frame's age bound must be finite and >= 0 s (0: "
        "derived from the camera and the encoder)");
  max_age_s_.store(seconds);
}

double CameraVisualState::frame_age_bound_s() const {
  const double set = max_age_s_.load();
  if (set > 0) return set;
  const double derived = auto_bound_s_.load();
  return derived > 0 ? derived : kProvisionalBound_s;
}

bool CameraVisualState::build(const VecF& observation, VecF& state, std::int64_t& camera_frame) {
  for (int i = 0; i < vision::kPoseDim && i < observation.size(); ++i) {
    pose_[std::size_t(i)].store(observation[i], std::memory_order_relaxed);
  }
  late_ = false;
  camera_frame = -1;
  const auto e = newest_.latest();
  if (!e || e->generation != generation_.load() || e->state.size() != vision::kVisualStateDim) {
    return false;
  }
  // A stalled or unplugged camera leaves its last state here: never act on it past the bound.
  const auto now = std::chrono::steady_clock::now().time_since_epoch();
  const double age_s =
      double(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count() - e->stamp_ns) *
      1e-9;
  if (age_s > frame_age_bound_s()) {
    late_ = true;
    return false;
  }
  state = e->state;
  // The freshest pose in front; features and reservoir are those of the newest frame.
  for (int i = 0; i < vision::kPoseDim && i < observation.size(); ++i) state[i] = observation[i];
  camera_frame = e->frame;
  return true;
}

devices::DeviceStatus CameraVisualState::status() const {
  if (failed_.load()) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    return {devices::Health::kFailed, error_};
  }
  if (encoded_.load() == 0)
    return {devices::Health::kConnecting, "waiting for the first camera frame"};
  const auto ms = [](double s) { return std::to_string(int(s * 1000.0 + 0.5)) + " ms"; };
  std::string bound = "frames older than " + ms(frame_age_bound_s()) + " hold";
  if (frame_age_bound_automatic()) {
    bound += frame_interval_s() > 0
                 ? " (from the " + ms(frame_interval_s()) + " frame interval and the " +
                       ms(calibration_encode_s()) + " encoding)"
                 : " (until " + std::to_string(kCalibrationFrames) + " frames are measured)";
  } else {
    bound += " (set)";
  }
  return {devices::Health::kOk, "encoder " + pipeline_->encoder().name() + ", " +
                                    ms(mean_encode_us_.load() * 1e-6) + " per frame; " + bound};
}

void CameraVisualState::calibrate(const devices::Frame& frame) {
  // Once, from the first frames: the interval at which new frames reach the encoder (the median
  // gap, so that a pause between episodes does not count) and the encoder's mean time. A
  // stalling camera later must not stretch the bound.
  if (auto_bound_s_.load() > 0) return;
  if (last_stamp_ns_ != 0 && frame.stamp_ns > last_stamp_ns_)
    gaps_s_.push_back(double(frame.stamp_ns - last_stamp_ns_) * 1e-9);
  last_stamp_ns_ = frame.stamp_ns;
  if (int(gaps_s_.size()) < kCalibrationFrames) return;
  std::nth_element(gaps_s_.begin(), gaps_s_.begin() + gaps_s_.size() / 2, gaps_s_.end());
  const double interval = gaps_s_[gaps_s_.size() / 2];
  const double encode = mean_encode_us_.load() * 1e-6;
  frame_interval_s_.store(interval);
  calibration_encode_s_.store(encode);
  auto_bound_s_.store(2.0 * std::max(interval, encode) + 2.0 * encode);
}

void CameraVisualState::run() {
  devices::Frame frame;
  std::int64_t generation = -1;
  VecF pose(vision::kPoseDim);
  while (!stop_.load()) {
    if (!camera_->latest(frame)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    const std::int64_t g = generation_.load();
    if (g != generation) {
      pipeline_->reset();
      generation = g;
    }
    for (int i = 0; i < vision::kPoseDim; ++i)
      pose[i] = pose_[std::size_t(i)].load(std::memory_order_relaxed);
    auto e = std::make_shared<Encoded>();
    try {
      const auto t0 = std::chrono::steady_clock::now();
      pipeline_->update(frame.image, pose, e->state);
      const double us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      const double m = mean_encode_us_.load();
      mean_encode_us_.store(m == 0 ? us : 0.9 * m + 0.1 * us);
    } catch (const std::exception& ex) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      error_ = std::string("encoding a camera frame failed: ") + ex.what();
      failed_.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    e->frame = frame.index;
    e->stamp_ns = frame.stamp_ns;
    e->generation = g;
    newest_.publish(std::move(e));
    encoded_.fetch_add(1);
    calibrate(frame);
  }
}

}  // namespace cubedagger::session
