// VideoCamera: OpenCV VideoCapture on a reader thread that keeps only the newest frame.

#include "cubedagger/devices/video_camera.hpp"

#include <sys/stat.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace cubedagger::devices {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool path_exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

std::string seconds_text(int ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2g s", ms / 1000.0);
  return buf;
}

// An 8-bit, 3-channel BGR frame of the requested size.
cv::Mat to_bgr(const cv::Mat& in, int width, int height) {
  cv::Mat img = in;
  if (img.depth() != CV_8U) {
    cv::Mat tmp;
    img.convertTo(tmp, CV_8U);
    img = tmp;
  }
  if (img.channels() == 1) {
    cv::Mat tmp;
    cv::cvtColor(img, tmp, cv::COLOR_GRAY2BGR);
    img = tmp;
  } else if (img.channels() == 4) {
    cv::Mat tmp;
    cv::cvtColor(img, tmp, cv::COLOR_BGRA2BGR);
    img = tmp;
  }
  if (img.cols != width || img.rows != height) {
    cv::Mat tmp;
    cv::resize(img, tmp, cv::Size(width, height), 0, 0, cv::INTER_AREA);
    img = tmp;
  }
  return img;
}

}  // namespace

VideoCamera::VideoCamera(std::string source, VideoCameraOptions options)
    : source_(std::move(source)), options_(options) {
  if (source_.empty())
    throw std::invalid_argument(
        "camera source is empty: give a device index (0), a device path (/dev/video0), a video "
        "file or a stream URL");
  if (options_.width < 1 || options_.height < 1 || !(options_.fps > 0.0))
    throw std::invalid_argument(
        "camera " + source_ + ": width, height and fps must be positive (got " +
        std::to_string(options_.width) + "x" + std::to_string(options_.height) + " at " +
        std::to_string(options_.fps) + " Hz)");
  if (options_.stream_timeout_ms < 1)
    throw std::invalid_argument("camera " + source_ + ": stream_timeout_ms must be >= 1");
  if (options_.backoff_initial_ms < 1 || options_.backoff_max_ms < options_.backoff_initial_ms)
    throw std::invalid_argument("camera " + source_ +
                                ": backoff_initial_ms must be >= 1 and <= backoff_max_ms");
  if (all_digits(source_) || source_.rfind("/dev/video", 0) == 0)
    kind_ = Kind::kDevice;
  else if (source_.find("://") != std::string::npos)
    kind_ = Kind::kUrl;
  else
    kind_ = Kind::kFile;
  status_ = {Health::kConnecting, "camera " + source_ + " not started"};
}

VideoCamera::~VideoCamera() { stop(); }

std::string VideoCamera::name() const {
  switch (kind_) {
    case Kind::kDevice:
      return "camera " + source_;
    case Kind::kUrl:
      return "stream " + source_;
    case Kind::kFile:
      break;
  }
  return "video file " + source_;
}

void VideoCamera::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  set_status(Health::kConnecting, "opening " + name());
  thread_ = std::thread([this] { run(); });
}

void VideoCamera::stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(wait_mutex_);
    stop_ = true;
  }
  wait_cv_.notify_all();
  thread_.join();
  set_status(Health::kDisconnected, name() + " stopped by the application");
}

bool VideoCamera::latest(Frame& out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (frame_.index <= out.index || frame_.image.empty()) return false;
  frame_.image.copyTo(out.image);
  out.index = frame_.index;
  out.stamp_ns = frame_.stamp_ns;
  return true;
}

DeviceStatus VideoCamera::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (status_.health == Health::kOk && last_frame_ns_ > 0) {
    const double idle_ms = (now_ns() - last_frame_ns_) * 1e-6;
    if (idle_ms > options_.stall_ms) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.0f ms", idle_ms);
      return {Health::kDisconnected, name() + " delivered no frame for " + buf +
                                         " (stalled): check the camera, cable or network"};
    }
  }
  return status_;
}

double VideoCamera::fps() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::int64_t cutoff = now_ns() - 1'000'000'000;
  return static_cast<double>(std::count_if(recent_stamps_ns_.begin(), recent_stamps_ns_.end(),
                                           [&](std::int64_t t) { return t > cutoff; }));
}

void VideoCamera::set_status(Health h, std::string message) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = {h, std::move(message)};
}

bool VideoCamera::wait_ms(int ms) {
  std::unique_lock<std::mutex> lock(wait_mutex_);
  return !wait_cv_.wait_for(lock, std::chrono::milliseconds(ms), [this] { return stop_.load(); });
}

bool VideoCamera::open_capture(cv::VideoCapture& cap) const {
  if (kind_ == Kind::kDevice) {
    if (all_digits(source_)) return cap.open(std::stoi(source_), cv::CAP_V4L2);
    return cap.open(source_, cv::CAP_V4L2);
  }
  // FFmpeg reads files and streams; the fallbacks are OpenCV's own MJPEG-in-AVI reader and
  // GStreamer. CAP_ANY is avoided: it also tries image sequences and floods the log.
  const int backends[2] = {cv::CAP_FFMPEG,
                           kind_ == Kind::kFile ? cv::CAP_OPENCV_MJPEG : cv::CAP_GSTREAMER};
  // Streams get FFmpeg's open and read time-outs so that a dead sender is noticed (and stop()
  // returns) within stream_timeout_ms instead of FFmpeg's default of many seconds.
  const std::vector<int> params =
      kind_ == Kind::kUrl
          ? std::vector<int>{cv::CAP_PROP_OPEN_TIMEOUT_MSEC, options_.stream_timeout_ms,
                             cv::CAP_PROP_READ_TIMEOUT_MSEC, options_.stream_timeout_ms}
          : std::vector<int>{};
  for (int api : backends) {
    if (cap.open(source_, api, params)) return true;
  }
  return false;
}

std::string VideoCamera::missing_file_message(bool ever_opened) const {
  return ever_opened
             ? "video file " + source_ +
                   " vanished (deleted or moved): put it back or choose another source"
             : "video file " + source_ + " does not exist: check the path or choose another source";
}

std::string VideoCamera::open_failure_message() const {
  if (kind_ == Kind::kDevice) {
    const std::string dev = all_digits(source_) ? "/dev/video" + source_ : source_;
    return path_exists(dev) ? "cannot open camera " + dev +
                                  " (V4L2): it may be in use by another program, or you may lack "
                                  "permission (add yourself to group 'video')"
                            : "no camera at " + dev + ": plug it in or choose another index";
  }
  if (kind_ == Kind::kUrl)
    return "cannot open stream " + source_ +
           ": check the URL, the network and that the sender is running";
  return "cannot read video file " + source_ +
         " as a video (unsupported codec, truncated or not a video)";
}

std::string VideoCamera::no_frames_message() const {
  if (kind_ == Kind::kFile)
    return "video file " + source_ +
           " has no readable frames (empty, truncated or corrupt): replace it";
  if (kind_ == Kind::kDevice)
    return "camera " + source_ + " stopped delivering frames (unplugged?): reconnect it";
  return "stream " + source_ + " stopped delivering frames: check the sender and the network";
}

double VideoCamera::configure(cv::VideoCapture& cap) const {
  if (kind_ == Kind::kDevice) {
    cap.set(cv::CAP_PROP_FRAME_WIDTH, options_.width);
    cap.set(cv::CAP_PROP_FRAME_HEIGHT, options_.height);
    cap.set(cv::CAP_PROP_FPS, options_.fps);
  }
  const double source_fps = cap.get(cv::CAP_PROP_FPS);
  return source_fps > 0.0 && source_fps < 1000.0 ? source_fps : options_.fps;
}

bool VideoCamera::deliver_frames(cv::VideoCapture& cap, double source_fps, std::int64_t& index) {
  const bool pace = kind_ == Kind::kFile && options_.pace_files;
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / source_fps));
  bool got_frame = false;
  auto due = std::chrono::steady_clock::now();
  while (!stop_) {
    cv::Mat raw;  // a fresh buffer per frame: the published one is never written again
    if (!cap.read(raw) || raw.empty()) break;
    const std::int64_t read_ns = now_ns();  // capture time of a device or stream frame
    got_frame = true;
    ++frames_read_;
    cv::Mat img = to_bgr(raw, options_.width, options_.height);
    if (pace) {
      const auto now = std::chrono::steady_clock::now();
      if (due > now) {
        std::unique_lock<std::mutex> lock(wait_mutex_);
        if (wait_cv_.wait_until(lock, due, [this] { return stop_.load(); })) break;
      } else if (now - due > period) {
        due = now;  // fell behind (machine busy): do not burst to catch up
      }
      due += period;
    }
    // Files: the frame "happens" when its turn comes in the file's pacing.
    publish(img, pace ? now_ns() : read_ns, ++index);
  }
  return got_frame;
}

void VideoCamera::publish(const cv::Mat& img, std::int64_t stamp_ns, std::int64_t index) {
  std::lock_guard<std::mutex> lock(mutex_);
  frame_.image = img;
  frame_.index = index;
  frame_.stamp_ns = stamp_ns;
  last_frame_ns_ = stamp_ns;
  recent_stamps_ns_.push_back(stamp_ns);
  while (!recent_stamps_ns_.empty() && recent_stamps_ns_.front() < stamp_ns - 1'000'000'000)
    recent_stamps_ns_.pop_front();
  if (status_.health != Health::kOk) status_ = {Health::kOk, name() + " delivering frames"};
}

void VideoCamera::run() {
  int backoff_ms = options_.backoff_initial_ms;
  std::int64_t index = 0;
  bool ever_opened = false;
  bool reopen_now = false;  // a looping file reached its end: reopen without waiting
  auto fail_and_wait = [&](Health h, const std::string& what) {
    set_status(h, what + "; retrying in " + seconds_text(backoff_ms));
    const bool go_on = wait_ms(backoff_ms);
    backoff_ms = std::min(backoff_ms * 2, options_.backoff_max_ms);
    return go_on;
  };

  while (!stop_) {
    if (kind_ == Kind::kFile && !path_exists(source_)) {
      if (!fail_and_wait(ever_opened ? Health::kDisconnected : Health::kFailed,
                         missing_file_message(ever_opened)))
        break;
      continue;
    }
    cv::VideoCapture cap;
    if (!open_capture(cap)) {
      if (!fail_and_wait(ever_opened ? Health::kDisconnected : Health::kConnecting,
                         open_failure_message()))
        break;
      continue;
    }
    const double source_fps = configure(cap);
    ++opens_;
    if (!reopen_now) {
      char buf[96];
      std::snprintf(buf, sizeof buf, " (%.0fx%.0f at %.3g Hz)", cap.get(cv::CAP_PROP_FRAME_WIDTH),
                    cap.get(cv::CAP_PROP_FRAME_HEIGHT), source_fps);
      set_status(Health::kOk, name() + " open" + buf);
    }
    ever_opened = true;
    reopen_now = false;

    const bool got_frame = deliver_frames(cap, source_fps, index);
    cap.release();
    if (stop_) break;
    if (got_frame) backoff_ms = options_.backoff_initial_ms;
    if (kind_ == Kind::kFile && got_frame) {
      if (options_.loop) {
        reopen_now = true;  // end of file: play it again (reopened by path to notice deletion)
        continue;
      }
      set_status(Health::kDisconnected,
                 "video file " + source_ + " ended (looping is off): restart the camera to replay");
      std::unique_lock<std::mutex> lock(wait_mutex_);
      wait_cv_.wait(lock, [this] { return stop_.load(); });
      break;
    }
    if (!fail_and_wait(Health::kDisconnected, no_frames_message())) break;
  }
}

}  // namespace cubedagger::devices
