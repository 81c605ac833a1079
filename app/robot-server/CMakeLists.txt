# cubedagger-scoop-server: the simulated scooping robot behind the robot link, in its own process
# (the robot side of the studio's real path: UDP targets in, MJPEG camera stream out).
if(NOT TARGET cubedagger::scoop OR NOT TARGET cubedagger::link)
  return()
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
add_executable(cubedagger-scoop-server scoop_server_main.cpp scoop_control.cpp camera_stream.cpp
  mjpeg_server.cpp)
target_link_libraries(cubedagger-scoop-server PRIVATE cubedagger::scoop cubedagger::link
  cubedagger::options opencv_imgcodecs Threads::Threads)
cubedagger_target_defaults(cubedagger-scoop-server)
install(TARGETS cubedagger-scoop-server RUNTIME DESTINATION bin)
