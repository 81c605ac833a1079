# The replay's figures: the cost of keeping camera frames (bytes and encode time per frame, on the
# simulated scooping robot's camera), and seeks in a 54k-step session through the replay window's
# code (record::SessionReplay, ui::ReplayWindow). Run: build/bench/bench_replay
if(TARGET cubedagger_record AND TARGET cubedagger_ui AND TARGET cubedagger::scoop)
  add_executable(bench_replay ${CMAKE_CURRENT_LIST_DIR}/bench_replay.cpp)
  target_link_libraries(bench_replay PRIVATE cubedagger::ui cubedagger::record cubedagger::scoop)
  cubedagger_target_defaults(bench_replay)
endif()
