# The one option parser of the project's programs: the `cubedagger` sub-commands, the robot server
# and the tools. Standard C++ only.
add_library(cubedagger_options STATIC src/options.cpp)
add_library(cubedagger::options ALIAS cubedagger_options)
target_include_directories(cubedagger_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
cubedagger_target_defaults(cubedagger_options)
