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
if(TARGET cubedagger::input)
  cubedagger_add_test(test_rate_teacher
    SOURCES test_rate_teacher.cpp
    LIBS cubedagger::session cubedagger::input
    LABELS session devices
    TIMEOUT 60)
endif()
