#pragma once
// The camera frames a recorded session keeps (session format 3): every N steps the control
// thread names the step it just recorded, wait-free (one atomic store and a notify), and this
// thread copies the camera's newest frame, scales it down, encodes it as JPEG and hands it to the
// recorder, which commits it with the steps. The control loop never waits for the camera's lock,
// the encoder or the disk; while the encoder is busy newer requests replace older ones (skipped
// frames are counted), so a loop faster than the encoder keeps fewer frames, never waits.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "cubedagger/devices/camera.hpp"
#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/recorder.hpp"

namespace cubedagger::studio {

class FrameTap {
 public:
  FrameTap(std::shared_ptr<devices::Camera> camera, record::FrameOptions options);
  ~FrameTap();
  FrameTap(const FrameTap&) = delete;
  FrameTap& operator=(const FrameTap&) = delete;

  const record::FrameOptions& options() const { return options_; }
  /// Between episodes (any thread): the recorder the next frames go to (null: none).
  void set_recorder(std::shared_ptr<record::Recorder> recorder);
  /// Control thread, after the step was pushed: keep a frame for it when its index is a multiple
  /// of every_steps. Wait-free and allocation-free.
  void step_recorded(std::int64_t episode, std::int64_t step) noexcept;

  std::uint64_t encoded() const { return encoded_.load(); }
  std::uint64_t skipped() const { return skipped_.load(); }  ///< replaced while the encoder ran
  double max_encode_ms() const { return max_encode_us_.load() * 1e-3; }

 private:
  void run();

  std::shared_ptr<devices::Camera> camera_;
  record::FrameOptions options_;
  std::mutex recorder_mutex_;
  std::shared_ptr<record::Recorder> recorder_;  // guarded by recorder_mutex_
  // The newest request: (episode << 40 | step) + 1; 0 is none, kStop ends the thread.
  std::atomic<std::uint64_t> request_{0};
  std::atomic<std::uint64_t> requests_{0}, encoded_{0}, skipped_{0}, max_encode_us_{0};
  std::thread thread_;
};

}  // namespace cubedagger::studio
