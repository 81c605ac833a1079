# Cameras through OpenCV's VideoCapture: V4L2 devices, video files and stream URLs.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio)

add_library(cubedagger_camera STATIC src/video_camera.cpp)
add_library(cubedagger::camera ALIAS cubedagger_camera)
target_include_directories(cubedagger_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${OpenCV_INCLUDE_DIRS})
target_link_libraries(cubedagger_camera PUBLIC cubedagger::devices_common opencv_core
  opencv_imgproc opencv_videoio Threads::Threads)
cubedagger_target_defaults(cubedagger_camera)
