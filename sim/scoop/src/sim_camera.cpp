#include "cubedagger/scoop/sim_camera.hpp"

#include <chrono>
#include <memory>

#include "cubedagger/scoop/offscreen_renderer.hpp"

namespace cubedagger::scoop {
namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SimCamera::SimCamera(const ScoopRobot& robot, SimCameraConfig config)
    : robot_(robot), config_(std::move(config)) {
  status_ = {devices::Health::kConnecting, "not started"};
}

SimCamera::~SimCamera() { stop(); }

void SimCamera::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = {devices::Health::kConnecting, "starting the renderer"};
  }
  thread_ = std::thread([this] { run(); });
}

void SimCamera::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (status_.health != devices::Health::kFailed) {
    status_ = {devices::Health::kDisconnected, "stopped"};
  }
  frame_cv_.notify_all();
}

void SimCamera::run() {
  std::unique_ptr<CameraRenderer> renderer;
  try {
    renderer = std::make_unique<CameraRenderer>(robot_.model(), config_.width, config_.height,
                                                config_.camera);
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = {devices::Health::kFailed, e.what()};
    frame_cv_.notify_all();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    gl_renderer_ = renderer->gl_renderer();
    status_ = {devices::Health::kOk, "rendering with " + gl_renderer_};
  }
  PhysicsSnapshot snap;
  std::int64_t last_sequence = -1;
  auto next_slot = std::chrono::steady_clock::now();
  const auto period = config_.max_fps > 0
                          ? std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(1.0 / config_.max_fps))
                          : std::chrono::steady_clock::duration::zero();
  while (!stop_) {
    if (!robot_.wait_snapshot(snap, last_sequence, 50)) continue;
    if (period.count() > 0) {
      // At most max_fps: wait for the next slot, then take the newest snapshot.
      while (!stop_ && std::chrono::steady_clock::now() < next_slot) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      robot_.wait_snapshot(snap, snap.sequence, 0);
      next_slot = std::max(next_slot + period, std::chrono::steady_clock::now());
    }
    last_sequence = snap.sequence;
    cv::Mat image;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      renderer->render(snap, image);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      status_ = {devices::Health::kFailed, std::string("rendering failed: ") + e.what()};
      frame_cv_.notify_all();
      return;
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const std::int64_t stamp = now_ns();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      newest_.image = image;  // a new buffer per frame: readers may keep the old one
      newest_.index = snap.sequence;
      newest_.stamp_ns = stamp;
      stamps_ns_.push_back(stamp);
      while (!stamps_ns_.empty() && stamps_ns_.front() < stamp - 1'000'000'000) {
        stamps_ns_.pop_front();
      }
      render_ms_.push_back(ms);
      if (render_ms_.size() > 100) render_ms_.pop_front();
    }
    ++rendered_;
    frame_cv_.notify_all();
  }
}

bool SimCamera::latest(devices::Frame& out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (newest_.index <= out.index || newest_.image.empty()) return false;
  out.image = newest_.image;
  out.index = newest_.index;
  out.stamp_ns = newest_.stamp_ns;
  return true;
}

bool SimCamera::wait_frame(std::int64_t min_index, devices::Frame& out, int timeout_ms) const {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool ok = frame_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
    return (!newest_.image.empty() && newest_.index >= min_index) ||
           status_.health == devices::Health::kFailed;
  });
  if (!ok || newest_.image.empty() || newest_.index < min_index) return false;
  out.image = newest_.image;
  out.index = newest_.index;
  out.stamp_ns = newest_.stamp_ns;
  return true;
}

devices::DeviceStatus SimCamera::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

double SimCamera::fps() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stamps_ns_.empty()) return 0.0;
  const std::int64_t horizon = now_ns() - 1'000'000'000;
  int n = 0;
  for (std::int64_t s : stamps_ns_) n += s >= horizon ? 1 : 0;
  return double(n);
}

double SimCamera::mean_render_ms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (render_ms_.empty()) return 0.0;
  double sum = 0;
  for (double v : render_ms_) sum += v;
  return sum / double(render_ms_.size());
}

std::string SimCamera::gl_renderer() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return gl_renderer_;
}

}  // namespace cubedagger::scoop
