# Tests of the simulated world: the MuJoCo tasks and experts (tasks) and the scooping robot (scoop).
add_subdirectory(tasks)
if(TARGET cubedagger::scoop)
  add_subdirectory(scoop)
endif()
