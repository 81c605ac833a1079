# Manual pages of the installed programs, generated from their --help by help2man (section 1,
# compressed as Debian wants them). Built with the programs when help2man is installed.
find_program(HELP2MAN help2man)
find_program(GZIP gzip)
if(NOT HELP2MAN OR NOT GZIP)
  message(STATUS "help2man or gzip not found: the package will have no manual pages")
  return()
endif()
set(_cd_man_programs
  "cubedagger|run the CubeDAgger simulation study and handle recorded sessions"
  "cubedagger-studio|operator GUI for teaching robots by interactive imitation learning"
  "cubedagger-robot-receiver|reference receiver of the CubeDAgger robot link"
  "cubedagger-scoop-server|the simulated scooping robot behind the CubeDAgger robot link"
  "cubedagger-spacemouse-monitor|show the SpaceMouse state as CubeDAgger Studio reads it"
  "cubedagger-sim-score|score the simulated experts of CubeDAgger Studio"
  "cubedagger-scoop-score|score the scripted expert of the simulated scooping robot"
  "cubedagger-scoop-camera|save a camera image of the simulated scooping robot")
set(_cd_man_outputs)
foreach(entry ${_cd_man_programs})
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 prog)
  list(GET parts 1 what)
  if(NOT TARGET ${prog})
    continue()
  endif()
  set(page ${CMAKE_CURRENT_BINARY_DIR}/man/${prog}.1)
  add_custom_command(OUTPUT ${page}.gz
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
    COMMAND ${CMAKE_COMMAND} -E env QT_QPA_PLATFORM=offscreen HOME=${CMAKE_CURRENT_BINARY_DIR}
            ${HELP2MAN} --no-info --section=1 --name=${what}
            --version-string=${PROJECT_VERSION} --output=${page} $<TARGET_FILE:${prog}>
    COMMAND ${GZIP} -9nf ${page}
    DEPENDS ${prog}
    COMMENT "Manual page of ${prog} (help2man)"
    VERBATIM)
  list(APPEND _cd_man_outputs ${page}.gz)
  install(FILES ${page}.gz DESTINATION share/man/man1)
endforeach()
add_custom_target(cubedagger_man_pages ALL DEPENDS ${_cd_man_outputs})
