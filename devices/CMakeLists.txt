# Devices: the hardware the programs drive. common (the status vocabulary and the input device
# interface every device shares), input (the SpaceMouse and its settings), camera (OpenCV
# cameras) and link (the UDP robot link and LinkedRobot, the environment over it). Each area
# adds its own library with its own include/cubedagger/devices/.
foreach(area common input camera link)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
