# Simulated robots (MuJoCo 2.2, headless) and their simulated experts.
find_package(mujoco REQUIRED)

add_library(cubedagger_sim STATIC
  src/mujoco_task.cpp
  src/resources.cpp
  src/disturbance.cpp
  src/linear_policy.cpp
  src/ars.cpp
  src/pendulum.cpp
  src/pusher.cpp
  src/hexaant.cpp
  src/halfcheetah_headstand.cpp
  src/tasks.cpp
)
add_library(cubedagger::sim ALIAS cubedagger_sim)
target_include_directories(cubedagger_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubedagger_sim PUBLIC cubedagger::core mujoco::mujoco Threads::Threads)
target_compile_definitions(cubedagger_sim PRIVATE
  CUBEDAGGER_SOURCE_RESOURCE_DIR="${CUBEDAGGER_SOURCE_RESOURCE_DIR}"
  CUBEDAGGER_INSTALL_RESOURCE_DIR="${CUBEDAGGER_INSTALL_RESOURCE_DIR}")
cubedagger_target_defaults(cubedagger_sim)

install(DIRECTORY ${CUBEDAGGER_SOURCE_RESOURCE_DIR}/models ${CUBEDAGGER_SOURCE_RESOURCE_DIR}/experts
  DESTINATION ${CUBEDAGGER_INSTALL_RESOURCE_DIR} OPTIONAL)
