# Devices: simulated robots (MuJoCo), experts, SpaceMouse, cameras, the visual state pipeline and
# the robot link, and the option parser every program shares. Each area adds its own library.
foreach(area options sim input camera vision scoop link session record)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
