# The visual state of the real-robot setting: an image encoder (DINOv2 through OpenCV's dnn module,
# or a built-in encoder that needs no weights) and an echo-state network.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc dnn)
add_library(cubedagger_vision STATIC
  src/encoder.cpp
  src/builtin_encoder.cpp
  src/colour_moments.cpp
  src/onnx_encoder.cpp
  src/echo_state.cpp
  src/visual_state.cpp
)
add_library(cubedagger::vision ALIAS cubedagger_vision)
target_include_directories(cubedagger_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubedagger_vision PUBLIC cubedagger::core opencv_core opencv_imgproc
  PRIVATE opencv_dnn)
cubedagger_target_defaults(cubedagger_vision)
