# Rate control on the scooping robot: the teacher's target integrating on its own or from the
# executed action (docs/devices.md, "Rate control").
# Run: nice -n 15 build/bench/bench_rate_origin [episodes] [steps per episode] [seed]
if(TARGET cubedagger_scoop AND TARGET cubedagger::teachers)
  add_executable(bench_rate_origin ${CMAKE_CURRENT_LIST_DIR}/bench_rate_origin.cpp)
  target_link_libraries(bench_rate_origin PRIVATE cubedagger::scoop cubedagger::session
    cubedagger::teachers)
  target_compile_definitions(bench_rate_origin PRIVATE
    CUBEDAGGER_RESOURCE_DIR="${CUBEDAGGER_SOURCE_RESOURCE_DIR}")
  cubedagger_target_defaults(bench_rate_origin)
endif()
