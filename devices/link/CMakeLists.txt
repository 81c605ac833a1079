# The robot link: the authenticated UDP target stream and the robot's state stream back (packet
# coding, the link key, the sender, the receiver's rule, the robot side shared by the robot
# programs with their link options and their loop, the robot profile) and LinkedRobot, the
# environment a program teaches over the link.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET GLOBAL libsodium)
find_package(nlohmann_json 3.11 REQUIRED)

add_library(cubedagger_link STATIC
  src/robot_link.cpp
  src/receiver_logic.cpp
  src/link_key.cpp
  src/robot_side.cpp
  src/robot_options.cpp
  src/robot_loop.cpp
  src/robot_profile.cpp
  src/linked_robot.cpp
)
add_library(cubedagger::link ALIAS cubedagger_link)
target_include_directories(cubedagger_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The CRC-32 is the core's (one wrapper over zlib); the MAC is libsodium's crypto_auth.
target_link_libraries(cubedagger_link PUBLIC cubedagger::devices_common cubedagger::core
  Threads::Threads PRIVATE PkgConfig::SODIUM nlohmann_json::nlohmann_json)
cubedagger_target_defaults(cubedagger_link)

