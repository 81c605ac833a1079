# The simulated world: the MuJoCo tasks and their experts (tasks) and the simulated scooping robot
# with its expert and its one EGL renderer (scoop).
foreach(area tasks scoop)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
