cubedagger_add_test(test_session
  SOURCES test_mailbox.cpp test_teaching_loop.cpp test_dataset_io.cpp
  LIBS cubedagger::session
  LABELS session
  TIMEOUT 120)
if(TARGET cubedagger::sim)
  cubedagger_add_test(test_session_pendulum
    SOURCES test_session_pendulum.cpp
    LIBS cubedagger::session cubedagger::sim
    LABELS session sim
    TIMEOUT 120)
endif()
if(TARGET cubedagger::teachers)
  cubedagger_add_test(test_rate_teacher
    SOURCES test_rate_teacher.cpp
    LIBS cubedagger::session cubedagger::teachers
    LABELS session devices
    TIMEOUT 60)
endif()
if(TARGET cubedagger::scoop AND TARGET cubedagger::record AND TARGET cubedagger::vision)
  # Prints the loop's worst tick while a policy is loaded and a session resumed (docs/gui.md);
  # not a test: numbers are reported, not asserted.
  add_executable(cubedagger-loop-measure measure_loop_jobs.cpp)
  target_link_libraries(cubedagger-loop-measure PRIVATE cubedagger::session cubedagger::scoop
    cubedagger::record)
  cubedagger_target_defaults(cubedagger-loop-measure)
endif()
if(TARGET cubedagger::vision)
  cubedagger_add_test(test_camera_visual_state
    SOURCES test_camera_visual_state.cpp
    LIBS cubedagger::session
    LABELS session vision
    TIMEOUT 120)
endif()
