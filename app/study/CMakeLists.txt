# The study: trial runners, the plan and its jobs, statistics, claims and departures, the report
# and its figures, as a library that the `cubedagger` front-end (app/cli) and the tests link.
# Cairo draws the figures (PNG and SVG), its FreeType backend sets their text.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo cairo-ft cairo-svg cairo-png freetype2)
find_package(nlohmann_json 3.11 REQUIRED)
# Boost.Math (header-only): the normal quantile of the statistics.
find_package(Boost 1.74 REQUIRED)

add_library(cubedagger_study STATIC
  src/interrupt.cpp
  src/job_runner.cpp
  src/table.cpp
  src/progress.cpp
  src/run_loop.cpp
  src/study.cpp
  src/plot.cpp
  src/report.cpp
  src/stats.cpp
  src/claims.cpp
  src/departure.cpp
)
add_library(cubedagger::study ALIAS cubedagger_study)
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
target_sources(cubedagger_study PRIVATE ${CUBEDAGGER_BUILD_INFO_CPP})
add_dependencies(cubedagger_study cubedagger_build_info)
target_include_directories(cubedagger_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubedagger_study
  PUBLIC cubedagger::core cubedagger::sim cubedagger::options nlohmann_json::nlohmann_json
  PRIVATE cubedagger::record Boost::headers PkgConfig::CAIRO)
cubedagger_target_defaults(cubedagger_study)

# The scooping robot's study, where the build has the scooping robot (MuJoCo, EGL, OpenCV).
if(TARGET cubedagger_scoop AND TARGET cubedagger_teachers)
  add_library(cubedagger_scoop_study STATIC src/scoop_study.cpp src/scoop_report.cpp)
  add_library(cubedagger::scoop_study ALIAS cubedagger_scoop_study)
  target_link_libraries(cubedagger_scoop_study
    PUBLIC cubedagger::study cubedagger::scoop PRIVATE cubedagger::teachers)
  cubedagger_target_defaults(cubedagger_scoop_study)
endif()
