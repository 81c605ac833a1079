// The scooping server's camera streaming (camera_stream.hpp).

#include "camera_stream.hpp"

#include <stdexcept>

namespace cubedagger::robot_server {

CameraStream::CameraStream(const scoop::ScoopRobot& robot, const std::string& bind, int port)
    : camera_(robot) {
  std::string error;
  const int fd = listen_tcp(bind, port, port_, error);
  if (fd < 0) throw std::runtime_error(error);
  camera_.start();
  server_ = std::make_unique<MjpegServer>(fd, camera_);  // the socket is the server's now
}

CameraStream::~CameraStream() {
  stop();
  server_.reset();
}

void CameraStream::stop() { camera_.stop(); }

}  // namespace cubedagger::robot_server
