#pragma once
// A camera read through OpenCV: a V4L2 device ("0", "/dev/video0"), a video file, or a stream
// URL ("rtsp://...", "http://..."). A reader thread keeps only the newest frame; a camera that
// vanishes is reported through status() and reopened with a growing back-off, and latest() never
// waits for it.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include "cubedagger/devices/camera.hpp"

namespace cv {
class VideoCapture;
}

namespace cubedagger::devices {

struct VideoCameraOptions {
  int width = 640;    ///< frames are delivered at this size (px); resized if the source differs
  int height = 480;   ///< (px)
  double fps = 30.0;  ///< requested from devices; pacing of files whose rate is unknown (Hz)
  bool loop = true;   ///< files: start again at the end
  /// Files: play at the file's own frame rate (true) or as fast as they decode (false).
  bool pace_files = true;
  int backoff_initial_ms = 250;  ///< first wait before reopening a vanished source
  int backoff_max_ms = 4000;     ///< the wait doubles up to this
  /// A source that delivered no frame for this long is reported as stalled (ms).
  int stall_ms = 1000;
  /// Streams (URLs): FFmpeg's time-out for opening and for each read (ms).
  int stream_timeout_ms = 3000;
};

class VideoCamera final : public Camera {
 public:
  enum class Kind { kDevice, kFile, kUrl };

  /// `source`: a device index ("0"), a device path ("/dev/video0"), a URL (contains "://"), or a
  /// file path. Nothing is opened before start(). Throws std::invalid_argument for an empty
  /// source or bad options.
  explicit VideoCamera(std::string source, VideoCameraOptions options = {});
  ~VideoCamera() override;
  VideoCamera(const VideoCamera&) = delete;
  VideoCamera& operator=(const VideoCamera&) = delete;

  std::string name() const override;
  void start() override;
  void stop() override;
  bool latest(Frame& out) const override;
  DeviceStatus status() const override;
  double fps() const override;

  Kind kind() const { return kind_; }
  /// Times the source was (re)opened successfully since start.
  std::int64_t opens() const { return opens_.load(); }
  /// Frames read from the source since start (each replaces the previous one).
  std::int64_t frames_read() const { return frames_read_.load(); }

 private:
  void run();
  bool open_capture(cv::VideoCapture& cap) const;
  double configure(cv::VideoCapture& cap) const;  // the frame rate to pace by, in Hz
  /// Reads and publishes frames until the source ends or stop(); true if one was read.
  bool deliver_frames(cv::VideoCapture& cap, double source_fps, std::int64_t& index);
  void publish(const cv::Mat& img, std::int64_t stamp_ns, std::int64_t index);
  std::string missing_file_message(bool ever_opened) const;
  std::string open_failure_message() const;
  std::string no_frames_message() const;
  void set_status(Health h, std::string message);
  bool wait_ms(int ms);  // false if stop() was requested meanwhile

  std::string source_;
  VideoCameraOptions options_;
  Kind kind_;

  mutable std::mutex mutex_;
  Frame frame_;
  DeviceStatus status_;
  std::deque<std::int64_t> recent_stamps_ns_;  // frames of the last second, for fps()
  std::int64_t last_frame_ns_ = 0;

  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> opens_{0};
  std::atomic<std::int64_t> frames_read_{0};
  std::mutex wait_mutex_;
  std::condition_variable wait_cv_;
  std::thread thread_;
};

}  // namespace cubedagger::devices
