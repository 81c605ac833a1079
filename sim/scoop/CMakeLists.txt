# The simulated scooping robot (MuJoCo 2.2): 6-D torso target pose at 30 Hz smoothed by a 90 Hz
# internal controller, a net, three balls, an onboard camera rendered headless through EGL.
find_package(mujoco REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)

add_library(cubedagger_scoop STATIC
  src/scoop_robot.cpp
  src/scoop_expert.cpp
  src/offscreen_renderer.cpp
  src/sim_camera.cpp
  src/visual_scoop.cpp
  src/privileged_scoop.cpp
  src/protocol.cpp
)
add_library(cubedagger::scoop ALIAS cubedagger_scoop)
target_include_directories(cubedagger_scoop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubedagger_scoop
  PUBLIC cubedagger::core cubedagger::devices_common cubedagger::sim cubedagger::vision
  mujoco::mujoco opencv_core
  PRIVATE opencv_imgproc OpenGL::EGL OpenGL::OpenGL Threads::Threads)
cubedagger_target_defaults(cubedagger_scoop)
