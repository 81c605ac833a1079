# The simulated teachers: the simulated human and the simulated operator (input devices over a
# task's expert) and, where the scooping robot is built, the simulated person who scoops from
# what it sees.
add_library(cubedagger_teachers STATIC
  src/simulated_human.cpp
  src/simulated_operator.cpp
)
add_library(cubedagger::teachers ALIAS cubedagger_teachers)
target_include_directories(cubedagger_teachers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cubedagger_teachers PUBLIC cubedagger::devices_common cubedagger::core
  Threads::Threads)
if(TARGET cubedagger::scoop)
  target_sources(cubedagger_teachers PRIVATE src/scoop_person.cpp)
  target_link_libraries(cubedagger_teachers PUBLIC cubedagger::scoop)
endif()
cubedagger_target_defaults(cubedagger_teachers)
