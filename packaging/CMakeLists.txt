# CPack packaging; one file per generator. project.cmake names the maintainers (one place).
include(${CMAKE_CURRENT_SOURCE_DIR}/project.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/man.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/deb.cmake OPTIONAL)
