# cubedagger-studio: the operator GUI. The studio library (session factory, options, unattended
# runner, replay command, scene view) is shared by the executable and the GUI tests.
if(NOT CUBEDAGGER_BUILD_GUI)
  return()
endif()
find_package(Qt6 REQUIRED COMPONENTS Widgets)
add_library(cubedagger_studio STATIC
  src/studio_factory.hpp
  src/studio_factory.cpp
  src/studio_options.hpp
  src/studio_options.cpp
  src/unattended_run.hpp
  src/unattended_run.cpp
  src/replay_command.hpp
  src/replay_command.cpp
  src/scene_painter.hpp
)
add_library(cubedagger::studio ALIAS cubedagger_studio)
set_target_properties(cubedagger_studio PROPERTIES AUTOMOC ON)
target_include_directories(cubedagger_studio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(cubedagger_studio PUBLIC cubedagger::ui)
# Optional parts: each is used when its library is part of the build.
foreach(dep sim input teachers scoop record)
  if(TARGET cubedagger::${dep})
    target_link_libraries(cubedagger_studio PUBLIC cubedagger::${dep})
    string(TOUPPER ${dep} DEP)
    target_compile_definitions(cubedagger_studio PUBLIC CUBEDAGGER_STUDIO_HAS_${DEP}=1)
  endif()
endforeach()
target_compile_definitions(cubedagger_studio PRIVATE
  CUBEDAGGER_SOURCE_RESOURCE_DIR="${CUBEDAGGER_SOURCE_RESOURCE_DIR}"
  CUBEDAGGER_INSTALL_RESOURCE_DIR="${CUBEDAGGER_INSTALL_RESOURCE_DIR}")
if(TARGET cubedagger::sim)
  target_sources(cubedagger_studio PRIVATE src/scene_painter.cpp)
endif()
# The 3-D scene view: the simulated world's offscreen renderer (EGL), as the scooping robot's
# camera.
if(TARGET cubedagger::scoop)
  target_sources(cubedagger_studio PRIVATE src/scene_renderer.hpp src/scene_renderer.cpp)
  target_compile_definitions(cubedagger_studio PUBLIC CUBEDAGGER_STUDIO_HAS_SCENE3D=1)
endif()
if(TARGET cubedagger::scoop AND TARGET cubedagger::link AND TARGET cubedagger::camera)
  # The real path: a robot over the UDP link (LinkedRobot) and a camera through OpenCV.
  target_link_libraries(cubedagger_studio PUBLIC cubedagger::link cubedagger::camera)
endif()
if(TARGET cubedagger::scoop)
  # The simulated robot's visual state in lockstep (--lockstep).
  target_sources(cubedagger_studio PRIVATE src/lockstep_visual_state.hpp
    src/lockstep_visual_state.cpp)
endif()
if(TARGET cubedagger::record)
  target_sources(cubedagger_studio PRIVATE src/session_recording.hpp src/session_recording.cpp
    src/session_results.hpp src/session_results.cpp
    src/frame_tap.hpp src/frame_tap.cpp)
endif()
cubedagger_target_defaults(cubedagger_studio)

add_executable(cubedagger-studio src/main.cpp)
target_link_libraries(cubedagger-studio PRIVATE cubedagger::studio)
cubedagger_target_defaults(cubedagger-studio)
install(TARGETS cubedagger-studio RUNTIME DESTINATION bin)
