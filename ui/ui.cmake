# cubedagger_ui: the operator GUI's widgets (Qt 6 Widgets, painted with QPainter) and the main
# window. It knows the teaching loop's snapshots, never the devices' internals.
find_package(Qt6 REQUIRED COMPONENTS Widgets)
set(CUBEDAGGER_UI_HEADERS
  include/cubedagger/ui/theme.hpp
  include/cubedagger/ui/history.hpp
  include/cubedagger/ui/weight_bars.hpp
  include/cubedagger/ui/dimension_strip.hpp
  include/cubedagger/ui/metrics_plot.hpp
  include/cubedagger/ui/evaluations_view.hpp
  include/cubedagger/ui/device_panel.hpp
  include/cubedagger/ui/image_view.hpp
  include/cubedagger/ui/keyboard_input.hpp
  include/cubedagger/ui/session_settings.hpp
  include/cubedagger/ui/session_dialog.hpp
  include/cubedagger/ui/main_window.hpp
  include/cubedagger/ui/safety_controls.hpp
)
add_library(cubedagger_ui STATIC
  ${CUBEDAGGER_UI_HEADERS}
  src/theme.cpp
  src/history.cpp
  src/weight_bars.cpp
  src/dimension_strip.cpp
  src/metrics_plot.cpp
  src/evaluations_view.cpp
  src/device_panel.cpp
  src/image_view.cpp
  src/keyboard_input.cpp
  src/session_settings.cpp
  src/session_dialog.cpp
  src/main_window.cpp
  src/safety_controls.cpp
)
add_library(cubedagger::ui ALIAS cubedagger_ui)
set_target_properties(cubedagger_ui PROPERTIES AUTOMOC ON)
target_include_directories(cubedagger_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
target_link_libraries(cubedagger_ui PUBLIC cubedagger::session Qt6::Widgets
  PRIVATE opencv_imgproc cubedagger::link)
# The replay window reads session files: with the recording library only.
if(TARGET cubedagger::record)
  target_sources(cubedagger_ui PRIVATE include/cubedagger/ui/replay_window.hpp
    src/replay_window.cpp)
  target_link_libraries(cubedagger_ui PUBLIC cubedagger::record)
  target_compile_definitions(cubedagger_ui PUBLIC CUBEDAGGER_UI_HAS_REPLAY=1)
endif()
if(TARGET cubedagger::input)
  # The SpaceMouse settings screen.
  target_sources(cubedagger_ui PRIVATE include/cubedagger/ui/spacemouse_dialog.hpp
    src/spacemouse_dialog.cpp)
  target_link_libraries(cubedagger_ui PUBLIC cubedagger::input)
endif()
cubedagger_target_defaults(cubedagger_ui)
