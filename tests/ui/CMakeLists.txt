# GUI tests: QtTest drives the main window on Qt's offscreen platform; the screenshot test runs a
# real X server (Xvfb) and writes PNGs of the window during a session.
if(NOT TARGET cubedagger::studio)
  return()
endif()
find_package(Qt6 REQUIRED COMPONENTS Test)

function(cubedagger_add_qt_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;ENV;WRAP" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  set_target_properties(${name} PROPERTIES AUTOMOC ON)
  target_link_libraries(${name} PRIVATE cubedagger::studio Qt6::Test)
  target_compile_definitions(${name} PRIVATE CUBEDAGGER_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
  cubedagger_target_defaults(${name})
  add_test(NAME ${name} COMMAND ${T_WRAP} $<TARGET_FILE:${name}>)
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "ui" ENVIRONMENT "${T_ENV}")
endfunction()

cubedagger_add_qt_test(test_ui_widgets
  SOURCES test_widgets.cpp
  ENV QT_QPA_PLATFORM=offscreen
  TIMEOUT 60)
cubedagger_add_qt_test(test_ui_main_window
  SOURCES test_main_window.cpp
  ENV QT_QPA_PLATFORM=offscreen
  TIMEOUT 120)
cubedagger_add_qt_test(test_ui_stop_reachable
  SOURCES test_stop_reachable.cpp
  ENV QT_QPA_PLATFORM=offscreen
  TIMEOUT 120)
cubedagger_add_qt_test(test_ui_physical_units
  SOURCES test_physical_units.cpp
  ENV QT_QPA_PLATFORM=offscreen
  TIMEOUT 60)
cubedagger_add_qt_test(test_ui_scoop_session
  SOURCES test_scoop_session.cpp
  ENV QT_QPA_PLATFORM=offscreen
  TIMEOUT 300)
set(CLI_EXE_ENV "")
if(TARGET cubedagger)
  set(CLI_EXE_ENV "CUBEDAGGER_CLI_EXE=$<TARGET_FILE:cubedagger>")
endif()
cubedagger_add_qt_test(test_ui_studio_cli
  SOURCES test_studio_cli.cpp
  ENV QT_QPA_PLATFORM=offscreen "CUBEDAGGER_STUDIO_EXE=$<TARGET_FILE:cubedagger-studio>"
      ${CLI_EXE_ENV}
  TIMEOUT 120)
if(TARGET cubedagger-scoop-server)
  cubedagger_add_qt_test(test_ui_real_path
    SOURCES test_real_path.cpp
    ENV QT_QPA_PLATFORM=offscreen "CUBEDAGGER_STUDIO_EXE=$<TARGET_FILE:cubedagger-studio>"
        "CUBEDAGGER_SCOOP_SERVER_EXE=$<TARGET_FILE:cubedagger-scoop-server>"
        "CUBEDAGGER_PROFILE_DIR=${PROJECT_SOURCE_DIR}/resources/profiles"
    TIMEOUT 240)
endif()
if(TARGET cubedagger::input AND TARGET cubedagger_fake_spacenavd)
  cubedagger_add_qt_test(test_ui_spacemouse_settings
    SOURCES test_spacemouse_settings.cpp
    ENV QT_QPA_PLATFORM=offscreen
    TIMEOUT 60)
  target_link_libraries(test_ui_spacemouse_settings PRIVATE cubedagger_fake_spacenavd)
endif()
find_program(XVFB_RUN xvfb-run)
if(XVFB_RUN)
  cubedagger_add_qt_test(test_ui_screenshot
    SOURCES test_screenshot.cpp
    WRAP ${XVFB_RUN} -a -s "-screen 0 1600x1000x24"
    ENV QT_QPA_PLATFORM=xcb
    TIMEOUT 120)
endif()
# The studio's learning settings against scoop-study's and `run`'s (one definition, presets).
if(TARGET cubedagger_scoop_study AND TARGET cubedagger::record)
  cubedagger_add_qt_test(test_ui_presets
    SOURCES test_presets.cpp
    ENV QT_QPA_PLATFORM=offscreen
    TIMEOUT 60)
  target_link_libraries(test_ui_presets PRIVATE cubedagger_scoop_study cubedagger::record)
endif()
# An unattended session whose SpaceMouse is lost ends after --pause-wait (the studio program, fed
# by a test double of spacenavd).
if(TARGET cubedagger::input AND TARGET cubedagger_fake_spacenavd AND TARGET cubedagger::record)
  cubedagger_add_qt_test(test_ui_unattended_pause
    SOURCES test_unattended_pause.cpp
    ENV QT_QPA_PLATFORM=offscreen "CUBEDAGGER_STUDIO_EXE=$<TARGET_FILE:cubedagger-studio>"
    TIMEOUT 120)
  target_link_libraries(test_ui_unattended_pause PRIVATE cubedagger_fake_spacenavd
    cubedagger::record)
endif()
# A lockstep studio session reproduces a scoop-study trial (the simulated scooping robot).
if(TARGET cubedagger_scoop_study)
  cubedagger_add_qt_test(test_ui_lockstep
    SOURCES test_lockstep.cpp
    ENV QT_QPA_PLATFORM=offscreen
    TIMEOUT 600)
  target_link_libraries(test_ui_lockstep PRIVATE cubedagger_scoop_study)
endif()
# The panel of the agent-alone evaluations, and its results kept in the session file.
if(TARGET cubedagger::record)
  find_package(SQLite3 REQUIRED)
  cubedagger_add_qt_test(test_ui_evaluations
    SOURCES test_evaluations.cpp
    ENV QT_QPA_PLATFORM=offscreen
    TIMEOUT 300)
  target_link_libraries(test_ui_evaluations PRIVATE cubedagger::record SQLite::SQLite3)
endif()
# The replay window, and the studio's --record-frames and --replay.
if(TARGET cubedagger::record)
  cubedagger_add_qt_test(test_ui_replay
    SOURCES test_replay.cpp
    ENV QT_QPA_PLATFORM=offscreen "CUBEDAGGER_STUDIO_EXE=$<TARGET_FILE:cubedagger-studio>"
    TIMEOUT 300)
  target_link_libraries(test_ui_replay PRIVATE cubedagger_record_test_support)
endif()
