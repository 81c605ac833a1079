# The headless command-line front-end `cubedagger`: links the core and the devices, never Qt Widgets.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs freetype)

# Reusable pieces (argument parsing, run loop, metrics CSV, study aggregation, plotting) and the
# sub-commands, as a library so that tests link them.
add_library(cubedagger_cli_lib STATIC
  src/interrupt.cpp
  src/table.cpp
  src/progress.cpp
  src/run_loop.cpp
  src/study.cpp
  src/plot.cpp
  src/report.cpp
  src/claims.cpp
  src/departure.cpp
  cmd_run.cpp
  cmd_eval.cpp
  cmd_sweep.cpp
  cmd_report.cpp
)
add_library(cubedagger::cli_lib ALIAS cubedagger_cli_lib)
# The build's provenance (commit, compiler, flags) for the study's records: regenerated at every
# build, rewritten only when it changes.
set(CUBEDAGGER_BUILD_INFO_CPP ${CMAKE_CURRENT_BINARY_DIR}/build_info_generated.cpp)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _cubedagger_build_type)
set(_cubedagger_flags "${CMAKE_BUILD_TYPE}: ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_cubedagger_build_type}}")
if(CUBEDAGGER_NATIVE)
  string(APPEND _cubedagger_flags " -march=native")
endif()
string(STRIP "${_cubedagger_flags}" _cubedagger_flags)
add_custom_target(cubedagger_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CUBEDAGGER_BUILD_INFO_CPP}
          "-DCOMPILER=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
          "-DFLAGS=${_cubedagger_flags}" -P ${PROJECT_SOURCE_DIR}/cmake/BuildInfo.cmake
  BYPRODUCTS ${CUBEDAGGER_BUILD_INFO_CPP}
  VERBATIM)
target_sources(cubedagger_cli_lib PRIVATE ${CUBEDAGGER_BUILD_INFO_CPP})
add_dependencies(cubedagger_cli_lib cubedagger_build_info)
target_include_directories(cubedagger_cli_lib PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR})
find_package(nlohmann_json 3.11 REQUIRED)
target_link_libraries(cubedagger_cli_lib
  PUBLIC cubedagger::core cubedagger::sim cubedagger::options nlohmann_json::nlohmann_json
  PRIVATE cubedagger::record opencv_core opencv_imgproc opencv_imgcodecs opencv_freetype)
cubedagger_target_defaults(cubedagger_cli_lib)

set(CUBEDAGGER_CLI_SOURCES main.cpp)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_session.cpp)
  list(APPEND CUBEDAGGER_CLI_SOURCES cmd_session.cpp)
else()
  list(APPEND CUBEDAGGER_CLI_SOURCES session_unavailable.cpp)
endif()
# The scooping robot's study, where the build has the scooping robot (MuJoCo, EGL, OpenCV).
if(TARGET cubedagger_scoop AND TARGET cubedagger_input)
  add_library(cubedagger_scoop_study STATIC src/scoop_study.cpp src/scoop_report.cpp
    cmd_scoop_study.cpp)
  add_library(cubedagger::scoop_study ALIAS cubedagger_scoop_study)
  target_include_directories(cubedagger_scoop_study PUBLIC
    ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(cubedagger_scoop_study
    PUBLIC cubedagger::cli_lib cubedagger::scoop PRIVATE cubedagger::input)
  cubedagger_target_defaults(cubedagger_scoop_study)
endif()

add_executable(cubedagger ${CUBEDAGGER_CLI_SOURCES})
if(TARGET cubedagger_scoop_study)
  target_link_libraries(cubedagger PRIVATE cubedagger_scoop_study)
  target_compile_definitions(cubedagger PRIVATE CUBEDAGGER_HAVE_SCOOP=1)
endif()
target_link_libraries(cubedagger PRIVATE cubedagger_cli_lib)
if(TARGET cubedagger_record)
  target_link_libraries(cubedagger PRIVATE cubedagger::record)
endif()
cubedagger_target_defaults(cubedagger)
install(TARGETS cubedagger RUNTIME DESTINATION bin)
