# The real-time teaching loop: drives an environment (simulated task or robot) with a teacher and
# the learning engine at a fixed rate, and publishes snapshots for the GUI. No Qt.
find_package(OpenCV REQUIRED COMPONENTS core)
add_library(cubedagger_session STATIC
  src/loop_timing.cpp
  src/teacher.cpp
  src/teaching_loop.cpp
  src/dataset_io.cpp
)
add_library(cubedagger::session ALIAS cubedagger_session)
target_include_directories(cubedagger_session PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${OpenCV_INCLUDE_DIRS})
target_link_libraries(cubedagger_session PUBLIC cubedagger::core cubedagger::devices_common
  opencv_core Threads::Threads)
cubedagger_target_defaults(cubedagger_session)
# The robot's visual state, when the vision library is part of the build.
if(TARGET cubedagger::vision)
  target_sources(cubedagger_session PRIVATE src/camera_visual_state.cpp)
  target_link_libraries(cubedagger_session PUBLIC cubedagger::vision)
  target_compile_definitions(cubedagger_session PUBLIC CUBEDAGGER_SESSION_HAS_VISION=1)
endif()
