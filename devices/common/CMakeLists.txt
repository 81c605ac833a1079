# The small library every device links: the shared status vocabulary (to_string(Health)), the
# camera interface (camera.hpp) and the six-axis input device interface (input.hpp) that the
# SpaceMouse, the keyboard and the simulated teachers implement.
add_library(cubedagger_devices_common STATIC src/status.cpp)
add_library(cubedagger::devices_common ALIAS cubedagger_devices_common)
target_include_directories(cubedagger_devices_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
cubedagger_target_defaults(cubedagger_devices_common)
