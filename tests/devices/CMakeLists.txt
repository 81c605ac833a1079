# Tests of the devices: the SpaceMouse and its settings, cameras and the robot link. The SpaceMouse test runs a fake
# spacenavd in a private mount namespace (it needs root or CAP_SYS_ADMIN and skips otherwise).

add_library(cubedagger_fake_spacenavd STATIC fake_spacenavd.cpp)
target_include_directories(cubedagger_fake_spacenavd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cubedagger_fake_spacenavd PUBLIC Threads::Threads)
cubedagger_target_defaults(cubedagger_fake_spacenavd)

cubedagger_add_test(test_spacemouse_config SOURCES test_spacemouse_config.cpp
  LIBS cubedagger::input LABELS devices TIMEOUT 60)
cubedagger_add_test(test_spacemouse SOURCES test_spacemouse.cpp
  LIBS cubedagger::input cubedagger_fake_spacenavd LABELS devices TIMEOUT 120)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio)
cubedagger_add_test(test_video_camera SOURCES test_video_camera.cpp
  LIBS cubedagger::camera LABELS devices TIMEOUT 120)

cubedagger_add_test(test_robot_link SOURCES test_robot_link.cpp
  LIBS cubedagger::link LABELS devices TIMEOUT 60)
target_compile_definitions(test_robot_link PRIVATE
  CUBEDAGGER_ROBOT_RECEIVER="$<TARGET_FILE:cubedagger-robot-receiver>"
  CUBEDAGGER_PROFILE_DIR="${PROJECT_SOURCE_DIR}/resources/profiles")
add_dependencies(test_robot_link cubedagger-robot-receiver)
cubedagger_add_test(test_robot_loop SOURCES test_robot_loop.cpp
  LIBS cubedagger::link LABELS devices TIMEOUT 60)

# The robot link's figures of docs/devices.md: authentication cost, attacks, state feedback.
add_executable(cubedagger-link-measure measure_link.cpp)
target_link_libraries(cubedagger-link-measure PRIVATE cubedagger::link PkgConfig::SODIUM)
cubedagger_target_defaults(cubedagger-link-measure)

# Prints the measured figures of docs/devices.md (not a test: numbers are reported, not asserted).
add_executable(cubedagger-devices-measure measure_devices.cpp)
target_link_libraries(cubedagger-devices-measure PRIVATE cubedagger::input cubedagger::camera
  cubedagger::link cubedagger_fake_spacenavd opencv_videoio)
if(TARGET cubedagger::scoop AND TARGET cubedagger::session)
  # Its faults mode runs the teaching loop with the simulated scooping robot.
  target_link_libraries(cubedagger-devices-measure PRIVATE cubedagger::scoop cubedagger::session)
  target_compile_definitions(cubedagger-devices-measure PRIVATE CUBEDAGGER_MEASURE_FAULTS=1)
endif()
cubedagger_target_defaults(cubedagger-devices-measure)
