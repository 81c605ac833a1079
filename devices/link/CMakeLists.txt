# The robot link: the UDP target stream (sender, packet coding, the receiver's hold/stop rule) and
# the reference receiver program.
add_library(cubedagger_link STATIC src/robot_link.cpp)
add_library(cubedagger::link ALIAS cubedagger_link)
target_include_directories(cubedagger_link PUBLIC ${PROJECT_SOURCE_DIR}/devices/include)
find_package(ZLIB REQUIRED)
target_link_libraries(cubedagger_link PUBLIC cubedagger::devices_common PRIVATE ZLIB::ZLIB)
cubedagger_target_defaults(cubedagger_link)

add_executable(cubedagger-robot-receiver tools/robot_receiver_main.cpp)
target_link_libraries(cubedagger-robot-receiver PRIVATE cubedagger::options cubedagger::link)
cubedagger_target_defaults(cubedagger-robot-receiver)
install(TARGETS cubedagger-robot-receiver RUNTIME DESTINATION bin)
