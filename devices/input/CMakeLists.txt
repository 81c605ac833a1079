# Teaching input: the SpaceMouse (libspnav + spacenavd) and its settings file.

# libspnav 1.0 ships no CMake or pkg-config file on Debian; its shared object leaves sincos/sqrt
# and the X11 symbols to the application, hence -lX11 -lm.
find_path(SPNAV_INCLUDE_DIR spnav.h REQUIRED)
find_library(SPNAV_LIBRARY spnav REQUIRED)
find_package(X11 REQUIRED)

add_library(cubedagger_input STATIC
  src/spacemouse.cpp
  src/spacemouse_config.cpp
)
add_library(cubedagger::input ALIAS cubedagger_input)
target_include_directories(cubedagger_input PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${SPNAV_INCLUDE_DIR})
target_link_libraries(cubedagger_input
  PUBLIC cubedagger::devices_common cubedagger::core Threads::Threads
  PRIVATE ${SPNAV_LIBRARY} X11::X11 m)
cubedagger_target_defaults(cubedagger_input)
