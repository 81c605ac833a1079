#include "frame_tap.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>

namespace cubedagger::studio {
namespace {

constexpr std::uint64_t kStop = ~std::uint64_t{0};
constexpr int kStepBits = 40;  // steps per episode below 2^40, episodes below 2^23

}  // namespace

FrameTap::FrameTap(std::shared_ptr<devices::Camera> camera, record::FrameOptions options)
    : camera_(std::move(camera)), options_(options) {
  thread_ = std::thread([this] { run(); });
}

FrameTap::~FrameTap() {
  request_.store(kStop);
  request_.notify_one();
  thread_.join();
}

void FrameTap::set_recorder(std::shared_ptr<record::Recorder> recorder) {
  std::lock_guard<std::mutex> lock(recorder_mutex_);
  recorder_ = std::move(recorder);
}

void FrameTap::step_recorded(std::int64_t episode, std::int64_t step) noexcept {
  if (options_.every_steps <= 0 || step % options_.every_steps != 0 || episode < 0 || step < 0)
    return;
  const std::uint64_t r =
      ((std::uint64_t(episode) << kStepBits) | (std::uint64_t(step) & ((1ull << kStepBits) - 1))) +
      1;
  // A request the encoder has not taken yet is replaced: it counts as skipped.
  const std::uint64_t before = request_.exchange(r);
  if (before == kStop) {
    request_.store(kStop);
    request_.notify_one();
    return;
  }
  if (before != 0) skipped_.fetch_add(1, std::memory_order_relaxed);
  requests_.fetch_add(1, std::memory_order_relaxed);
  request_.notify_one();
}

void FrameTap::run() {
  // Below the control loop, like the recorder's writer: it must never take the loop's turn.
  (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 5);
  devices::Frame frame;
  std::vector<std::uint8_t> jpeg;
  while (true) {
    request_.wait(0);
    const std::uint64_t r = request_.exchange(0);
    if (r == kStop) break;
    if (r == 0) continue;
    std::shared_ptr<record::Recorder> recorder;
    {
      std::lock_guard<std::mutex> lock(recorder_mutex_);
      recorder = recorder_;
    }
    if (!recorder || !camera_) continue;
    const auto t0 = std::chrono::steady_clock::now();
    camera_->latest(frame);  // false: no newer frame; the last one copied is still the newest
    int width = 0, height = 0;
    if (!record::encode_frame(frame.image, options_, jpeg, width, height)) continue;
    record::FrameRow row;
    row.episode = std::int64_t((r - 1) >> kStepBits);
    row.step = std::int64_t((r - 1) & ((1ull << kStepBits) - 1));
    row.camera_frame = frame.index;
    row.width = width;
    row.height = height;
    row.jpeg = jpeg;
    const auto us = std::uint64_t(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0)
            .count());
    if (us > max_encode_us_.load()) max_encode_us_.store(us);
    if (recorder->put_frame(std::move(row))) encoded_.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace cubedagger::studio
