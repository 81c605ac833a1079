#pragma once
// The robot's 902-D learning state built beside the control loop: a worker thread of its own
// encodes every new camera frame and feeds the echo-state network (tens of milliseconds per
// frame); the loop's tick only copies the newest state and puts the current pose in front.
// Built when the vision library is part of the build.

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/devices/camera.hpp"
#include "cubedagger/session/mailbox.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/vision/visual_state.hpp"

namespace cubedagger::session {

class CameraVisualState final : public StateBuilder {
 public:
  /// `camera` supplies the frames (its owner starts it); `pipeline` is used only on the worker.
  /// The environment's observation must start with the 6-D normalised pose.
  CameraVisualState(std::shared_ptr<devices::Camera> camera,
                    std::unique_ptr<vision::VisualStatePipeline> pipeline);
  ~CameraVisualState() override;

  std::string name() const override { return "camera visual state"; }
  int state_dim() const override { return vision::kVisualStateDim; }
  /// Copies the newest encoded state, with the pose from `observation` in front. Returns false
  /// until a frame has been encoded since the episode began, and while the newest encoded
  /// frame was captured longer ago than frame_age_bound_s() (late() is then true).
  bool build(const VecF& observation, VecF& state, std::int64_t& camera_frame) override;
  bool late() const override { return late_; }
  devices::DeviceStatus status() const override;

  /// The oldest camera frame a state may be built from, in seconds (before start()). 0 derives
  /// it once kCalibrationFrames new frames have reached the encoder: 2 max(frame interval,
  /// encoding time) + 2 encoding time, the frame interval being the median gap between the
  /// frames the encoder received (in a steady stream the newest state is about one interval and
  /// one encoding old: the bound allows one more of each); until then kProvisionalBound_s.
  void set_max_frame_age_s(double seconds);
  /// The bound in use (seconds) and whether it was derived (automatic) or set.
  double frame_age_bound_s() const;
  bool frame_age_bound_automatic() const { return max_age_s_.load() <= 0; }
  static constexpr int kCalibrationFrames = 30;
  static constexpr double kProvisionalBound_s = 1.0;
  /// The camera's frame interval and the mean encoding time (s) the automatic bound came from
  /// (0 before calibration).
  double frame_interval_s() const { return frame_interval_s_.load(); }
  double calibration_encode_s() const { return calibration_encode_s_.load(); }
  void start() override;
  void stop() override;
  void reset() override;

  /// Mean encoder time per frame over the last frames, microseconds; frames encoded so far.
  double mean_encode_us() const { return mean_encode_us_.load(); }
  std::int64_t frames_encoded() const { return encoded_.load(); }

 private:
  struct Encoded {
    VecF state;
    std::int64_t frame = -1;
    std::int64_t stamp_ns = 0;    ///< the frame's capture time (steady clock)
    std::int64_t generation = 0;  ///< episode generation the reservoir belonged to
  };
  void calibrate(const devices::Frame& frame);
  void run();

  std::shared_ptr<devices::Camera> camera_;
  std::unique_ptr<vision::VisualStatePipeline> pipeline_;
  LatestValue<Encoded> newest_;
  std::array<std::atomic<float>, vision::kPoseDim> pose_{};
  std::atomic<std::int64_t> generation_{0};
  std::atomic<bool> stop_{false};
  std::atomic<double> mean_encode_us_{0};
  std::atomic<std::int64_t> encoded_{0};
  std::atomic<bool> failed_{false};
  std::atomic<double> max_age_s_{0};         ///< set by the user; 0: automatic
  std::atomic<double> auto_bound_s_{0};      ///< derived at calibration (0 before)
  std::atomic<double> frame_interval_s_{0};  ///< measured at calibration
  std::atomic<double> calibration_encode_s_{0};
  std::int64_t last_stamp_ns_ = 0;  // worker thread only
  std::vector<double> gaps_s_;      // worker thread only, until calibrated
  bool late_ = false;               // loop thread only
  std::thread thread_;
  mutable std::mutex error_mutex_;
  std::string error_;  // guarded by error_mutex_
};

}  // namespace cubedagger::session
