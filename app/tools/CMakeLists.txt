# The small programs beside the three main ones: device tools (SpaceMouse monitor, the reference
# robot receiver) and the simulated world's tools (scores, the onboard camera, the person, ARS).

# A console monitor for a real SpaceMouse: prints the shaped axes, buttons and status.
add_executable(cubedagger-spacemouse-monitor spacemouse_monitor.cpp)
target_link_libraries(cubedagger-spacemouse-monitor PRIVATE cubedagger::options cubedagger::input)
cubedagger_target_defaults(cubedagger-spacemouse-monitor)
install(TARGETS cubedagger-spacemouse-monitor RUNTIME DESTINATION bin)

# The reference robot receiver: the robot's side of the UDP link (docs/devices.md).
add_executable(cubedagger-robot-receiver robot_receiver_main.cpp)
target_link_libraries(cubedagger-robot-receiver PRIVATE cubedagger::options cubedagger::link)
cubedagger_target_defaults(cubedagger-robot-receiver)
install(TARGETS cubedagger-robot-receiver RUNTIME DESTINATION bin)

# Prints each expert's score over 21 seeds (the table in docs/tasks.md).
add_executable(cubedagger-sim-score sim_score.cpp)
target_link_libraries(cubedagger-sim-score PRIVATE cubedagger::options cubedagger::sim)
cubedagger_target_defaults(cubedagger-sim-score)
install(TARGETS cubedagger-sim-score RUNTIME DESTINATION bin)

# Trains a linear expert by augmented random search (the command is in docs/tasks.md).
add_executable(cubedagger-sim-ars train_ars.cpp)
target_link_libraries(cubedagger-sim-ars PRIVATE cubedagger::options cubedagger::sim Threads::Threads)
cubedagger_target_defaults(cubedagger-sim-ars)

if(NOT TARGET cubedagger::scoop)
  return()
endif()

# Renders the onboard camera to a PNG and prints the renderer's per-frame cost.
add_executable(cubedagger-scoop-camera scoop_camera.cpp)
target_link_libraries(cubedagger-scoop-camera PRIVATE cubedagger::options cubedagger::scoop opencv_imgcodecs)
cubedagger_target_defaults(cubedagger-scoop-camera)
install(TARGETS cubedagger-scoop-camera RUNTIME DESTINATION bin)

# Prints the scripted expert's and a random policy's scores per seed (docs/scooping.md).
add_executable(cubedagger-scoop-score scoop_score.cpp)
target_link_libraries(cubedagger-scoop-score PRIVATE cubedagger::options cubedagger::scoop)
cubedagger_target_defaults(cubedagger-scoop-score)
install(TARGETS cubedagger-scoop-score RUNTIME DESTINATION bin)

# The simulated person alone, with or without a co-pilot; its teacher-alone criteria
# (docs/person.md).
add_executable(cubedagger-scoop-person scoop_person.cpp)
target_link_libraries(cubedagger-scoop-person PRIVATE cubedagger::options cubedagger::teachers)
cubedagger_target_defaults(cubedagger-scoop-person)
install(TARGETS cubedagger-scoop-person RUNTIME DESTINATION bin)

# A linear probe: how much of the balls' positions the image features carry (docs/learning.md).
add_executable(cubedagger-scoop-probe scoop_probe.cpp)
target_link_libraries(cubedagger-scoop-probe PRIVATE cubedagger::scoop)
cubedagger_target_defaults(cubedagger-scoop-probe)
