# Teaching input: SpaceMouse (libspnav + spacenavd) and the simulated human. Also the small
# library every device links for the shared status vocabulary (to_string(Health)).

add_library(cubedagger_devices_common STATIC src/status.cpp)
add_library(cubedagger::devices_common ALIAS cubedagger_devices_common)
target_include_directories(cubedagger_devices_common PUBLIC ${PROJECT_SOURCE_DIR}/devices/include)
cubedagger_target_defaults(cubedagger_devices_common)

# libspnav 1.0 ships no CMake or pkg-config file on Debian; its shared object leaves sincos/sqrt
# and the X11 symbols to the application, hence -lX11 -lm.
find_path(SPNAV_INCLUDE_DIR spnav.h REQUIRED)
find_library(SPNAV_LIBRARY spnav REQUIRED)
find_package(X11 REQUIRED)

add_library(cubedagger_input STATIC
  src/spacemouse.cpp
  src/spacemouse_config.cpp
  src/simulated_human.cpp
  src/simulated_operator.cpp
)
add_library(cubedagger::input ALIAS cubedagger_input)
target_include_directories(cubedagger_input PUBLIC ${PROJECT_SOURCE_DIR}/devices/include
  PRIVATE ${SPNAV_INCLUDE_DIR})
target_link_libraries(cubedagger_input
  PUBLIC cubedagger::devices_common cubedagger::core Threads::Threads
  PRIVATE ${SPNAV_LIBRARY} X11::X11 m)
cubedagger_target_defaults(cubedagger_input)

# A console monitor for a real SpaceMouse: prints the shaped axes, buttons and status.
add_executable(cubedagger-spacemouse-monitor tools/spacemouse_monitor.cpp)
target_link_libraries(cubedagger-spacemouse-monitor PRIVATE cubedagger::options cubedagger::input)
cubedagger_target_defaults(cubedagger-spacemouse-monitor)
install(TARGETS cubedagger-spacemouse-monitor RUNTIME DESTINATION bin)
