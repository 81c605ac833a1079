#pragma once
// The scooping server's camera streaming, apart from its target handling: the robot's onboard
// camera rendered from its physics (SimCamera) and served as MJPEG over HTTP on a TCP port of its
// own (MjpegServer), what the studio opens as `--camera http://HOST:PORT/`.

#include <cstdint>
#include <memory>
#include <string>

#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/scoop/sim_camera.hpp"
#include "mjpeg_server.hpp"

namespace cubedagger::robot_server {

class CameraStream {
 public:
  /// Listens on `bind`:`port` (0: any free port), then starts rendering `robot`'s onboard
  /// camera and serving its frames to every viewer. Throws std::runtime_error naming the
  /// problem and the fix (a bad address, a busy port).
  CameraStream(const scoop::ScoopRobot& robot, const std::string& bind, int port);
  /// Stops rendering, then closes the viewers' connections and the socket.
  ~CameraStream();
  CameraStream(const CameraStream&) = delete;
  CameraStream& operator=(const CameraStream&) = delete;

  /// Stops rendering (the viewers get no new frame).
  void stop();
  /// The TCP port listened on.
  int port() const { return port_; }
  /// JPEG frames sent to viewers so far.
  std::int64_t frames_sent() const { return server_->frames_sent(); }

 private:
  int port_ = 0;
  scoop::SimCamera camera_;
  std::unique_ptr<MjpegServer> server_;  // after camera_: destroyed before it
};

}  // namespace cubedagger::robot_server
