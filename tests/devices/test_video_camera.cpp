// VideoCamera on video files the test writes itself (MJPG in AVI needs no extra codec).

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "cubedagger/devices/video_camera.hpp"

using namespace cubedagger::devices;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {

constexpr int kW = 160, kH = 120;

int level_of(int file_frame) { return 10 + 4 * file_frame; }

// A file of `frames` uniform grey frames whose level encodes the frame number.
void write_video(const std::string& path, int frames, double fps) {
  cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(kW, kH));
  ASSERT_TRUE(w.isOpened()) << "cannot write " << path;
  for (int i = 0; i < frames; ++i) {
    cv::Mat img(kH, kW, CV_8UC3, cv::Scalar::all(level_of(i)));
    w.write(img);
  }
}

bool wait_until(const std::function<bool()>& pred, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return pred();
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

VideoCameraOptions small() {
  VideoCameraOptions o;
  o.width = kW;
  o.height = kH;
  return o;
}

class VideoCameraTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cubedagger_cam_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(VideoCameraTest, FilesArePacedAtTheirFrameRateAndLoop) {
  const std::string p = path("clip.avi");
  write_video(p, 20, 40.0);  // 0.5 s
  VideoCamera cam(p, small());
  EXPECT_EQ(cam.kind(), VideoCamera::Kind::kFile);
  cam.start();
  ASSERT_TRUE(wait_until([&] { return cam.status().ok(); }, 2000)) << cam.status().message;
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  // Paced at 40 Hz: about 52 frames in 1.3 s, not the hundreds a free-running decoder gives.
  EXPECT_GT(cam.frames_read(), 35);
  EXPECT_LT(cam.frames_read(), 65);
  EXPECT_GE(cam.opens(), 2);  // it looped
  EXPECT_NEAR(cam.fps(), 40.0, 8.0);
  Frame f;
  ASSERT_TRUE(cam.latest(f));
  EXPECT_EQ(f.image.cols, kW);
  EXPECT_EQ(f.image.rows, kH);
  EXPECT_EQ(f.image.type(), CV_8UC3);
  cam.stop();
}

TEST_F(VideoCameraTest, NewestFrameWinsAndNothingQueuesUp) {
  const std::string p = path("numbers.avi");
  write_video(p, 60, 30.0);
  VideoCamera cam(p, small());
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 2000)) << cam.status().message;
  for (int round = 0; round < 3; ++round) {
    const std::int64_t before = f.index;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a slow consumer
    ASSERT_TRUE(cam.latest(f));
    // It skipped the frames it missed (about 9 at 30 Hz) instead of handing out the next one.
    EXPECT_GE(f.index - before, 5) << "round " << round;
    // The frame is fresh: captured at most about two frame periods ago.
    EXPECT_LT((now_ns() - f.stamp_ns) * 1e-6, 80.0);
    // Its content is the file frame its index says (frame k is file frame (k - 1) mod 60).
    const int expected = level_of(static_cast<int>((f.index - 1) % 60));
    EXPECT_NEAR(cv::mean(f.image)[0], expected, 2.5) << "index " << f.index;
    // Asking again without a newer frame returns false and leaves the frame alone.
    Frame same = f;
    if (!cam.latest(same)) {
      EXPECT_EQ(same.index, f.index);
    }
  }
  cam.stop();
}

TEST_F(VideoCameraTest, DefaultSizeIs640x480) {
  const std::string p = path("small.avi");
  write_video(p, 5, 30.0);
  VideoCamera cam(p);
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 2000)) << cam.status().message;
  EXPECT_EQ(f.image.cols, 640);
  EXPECT_EQ(f.image.rows, 480);
  cam.stop();
}

TEST_F(VideoCameraTest, MissingFileIsReportedAndPickedUpWhenItAppears) {
  const std::string p = path("later.avi");
  VideoCamera cam(p, small());
  cam.start();
  ASSERT_TRUE(wait_until([&] { return cam.status().health == Health::kFailed; }, 500));
  const std::string m = cam.status().message;
  EXPECT_NE(m.find("does not exist"), std::string::npos) << m;
  EXPECT_NE(m.find(p), std::string::npos) << m;
  EXPECT_NE(m.find("retrying"), std::string::npos) << m;
  Frame f;
  EXPECT_FALSE(cam.latest(f));
  const std::string staging = path("staging.avi");
  write_video(staging, 10, 30.0);
  fs::rename(staging, p);
  // Back-off is 250 ms doubling to 4 s: the next attempt comes within about a second.
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 3000)) << cam.status().message;
  EXPECT_TRUE(cam.status().ok()) << cam.status().message;
  cam.stop();
}

TEST_F(VideoCameraTest, FileDeletedMidRunIsReportedAndNeverBlocksTheReader) {
  const std::string p = path("short.avi");
  write_video(p, 10, 50.0);  // 0.2 s
  VideoCamera cam(p, small());
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 2000)) << cam.status().message;
  fs::remove(p);
  ASSERT_TRUE(wait_until([&] { return cam.status().health == Health::kDisconnected; }, 2000));
  EXPECT_NE(cam.status().message.find("vanished"), std::string::npos) << cam.status().message;
  // The control loop keeps running: latest() returns at once, with no newer frame.
  const auto t0 = Clock::now();
  for (int i = 0; i < 1000; ++i) cam.latest(f);
  const double took_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  EXPECT_LT(took_ms, 250.0);  // about 1 us a call; slack for a loaded machine
  const auto opens = cam.opens();
  write_video(p, 10, 50.0);
  ASSERT_TRUE(wait_until([&] { return cam.opens() > opens && cam.status().ok(); }, 5000))
      << cam.status().message;
  cam.stop();
}

TEST_F(VideoCameraTest, FileTruncatedMidRunIsReported) {
  const std::string p = path("cut.avi");
  write_video(p, 10, 50.0);
  VideoCamera cam(p, small());
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 2000)) << cam.status().message;
  fs::resize_file(p, 64);  // the header is gone
  ASSERT_TRUE(wait_until([&] { return cam.status().health == Health::kDisconnected; }, 3000))
      << cam.status().message;
  const std::string m = cam.status().message;
  EXPECT_NE(m.find(p), std::string::npos) << m;
  EXPECT_TRUE(m.find("truncated") != std::string::npos) << m;
  cam.stop();
}

TEST_F(VideoCameraTest, NotAVideoAndMissingDeviceSayWhatIsWrong) {
  const std::string p = path("notes.avi");
  {
    FILE* f = std::fopen(p.c_str(), "w");
    std::fputs("this is not a video\n", f);
    std::fclose(f);
  }
  VideoCamera cam(p, small());
  cam.start();
  ASSERT_TRUE(wait_until(
      [&] {
        return !cam.status().ok() && cam.status().message.find("opening") == std::string::npos;
      },
      2000));
  EXPECT_NE(cam.status().message.find("truncated or not a video"), std::string::npos)
      << cam.status().message;
  cam.stop();

  VideoCamera dev("/dev/video97", small());
  EXPECT_EQ(dev.kind(), VideoCamera::Kind::kDevice);
  dev.start();
  ASSERT_TRUE(wait_until(
      [&] { return dev.status().message.find("no camera at /dev/video97") != std::string::npos; },
      2000))
      << dev.status().message;
  EXPECT_EQ(dev.fps(), 0.0);
  dev.stop();

  EXPECT_EQ(VideoCamera("3").kind(), VideoCamera::Kind::kDevice);
  EXPECT_EQ(VideoCamera("rtsp://camera.local/stream").kind(), VideoCamera::Kind::kUrl);
}

// A minimal HTTP/1.0 server on 127.0.0.1 that answers every request with one file.
class FileServer {
 public:
  /// `stall_after` >= 0: send only that many bytes of the body, then keep the connection open
  /// without sending more (a sender that hangs).
  explicit FileServer(const std::string& path, long stall_after = -1) : stall_after_(stall_after) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    body_ = ss.str();
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const int one = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(fd_, 8);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { run(); });
  }
  ~FileServer() { close(); }
  void close() {
    if (!thread_.joinable()) return;
    stop_ = true;
    thread_.join();
    for (int c : hung_) ::close(c);
    ::close(fd_);
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/clip.avi"; }
  int requests() const { return requests_.load(); }

 private:
  void run() {
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (c < 0) continue;
      ++requests_;
      std::string req;
      char buf[1024];
      while (req.find("\r\n\r\n") == std::string::npos) {
        const ssize_t n = ::recv(c, buf, sizeof buf, 0);
        if (n <= 0) break;
        req.append(buf, n);
      }
      const std::string head =
          "HTTP/1.0 200 OK\r\nContent-Type: video/x-msvideo\r\n"
          "Content-Length: " +
          std::to_string(body_.size()) + "\r\n\r\n";
      ::send(c, head.data(), head.size(), MSG_NOSIGNAL);
      if (stall_after_ >= 0) {
        ::send(c, body_.data(), std::min<std::size_t>(stall_after_, body_.size()), MSG_NOSIGNAL);
        hung_.push_back(c);  // closed only when the server stops
        continue;
      }
      ::send(c, body_.data(), body_.size(), MSG_NOSIGNAL);
      ::close(c);
    }
  }
  std::string body_;
  long stall_after_;
  std::vector<int> hung_;
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> requests_{0};
  std::thread thread_;
};

TEST_F(VideoCameraTest, StreamUrlPlaysAndItsLossIsReported) {
  const std::string p = path("served.avi");
  write_video(p, 15, 30.0);
  FileServer server(p);
  VideoCamera cam(server.url(), small());
  EXPECT_EQ(cam.kind(), VideoCamera::Kind::kUrl);
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 5000)) << cam.status().message;
  EXPECT_EQ(f.image.cols, kW);
  server.close();
  // Once the stream ends it cannot be reopened: reported, retried with back-off.
  ASSERT_TRUE(wait_until(
      [&] { return cam.status().message.find("cannot open stream") != std::string::npos; }, 5000))
      << cam.status().message;
  EXPECT_EQ(cam.status().health, Health::kDisconnected);
  EXPECT_NE(cam.status().message.find("retrying"), std::string::npos);
  cam.stop();
}

TEST_F(VideoCameraTest, HungStreamTimesOutIsReportedAndStopReturns) {
  const std::string p = path("hung.avi");
  write_video(p, 30, 30.0);
  FileServer server(p, static_cast<long>(fs::file_size(p) / 2));
  VideoCameraOptions o = small();
  o.stream_timeout_ms = 400;
  VideoCamera cam(server.url(), o);
  cam.start();
  Frame f;
  ASSERT_TRUE(wait_until([&] { return cam.latest(f); }, 5000)) << cam.status().message;
  ASSERT_TRUE(wait_until([&] { return cam.status().health == Health::kDisconnected; }, 3000))
      << cam.status().message;
  EXPECT_NE(cam.status().message.find(server.url()), std::string::npos) << cam.status().message;
  const auto t0 = Clock::now();
  cam.stop();
  const double stop_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  EXPECT_LT(stop_ms, 2000.0);  // bounded by the 400 ms read time-out, not FFmpeg's default
}

TEST_F(VideoCameraTest, BadArgumentsAreRefused) {
  EXPECT_THROW(VideoCamera(""), std::invalid_argument);
  VideoCameraOptions o;
  o.fps = 0;
  EXPECT_THROW(VideoCamera("0", o), std::invalid_argument);
  o = {};
  o.backoff_max_ms = 1;
  EXPECT_THROW(VideoCamera("0", o), std::invalid_argument);
}

}  // namespace
