# The learning engine: Eigen only, no Qt, no devices. Both front-ends link it.
add_library(cubedagger_core STATIC
  src/types.cpp
  src/random.cpp
  src/policy.cpp
  src/optimizer.cpp
  src/trainer.cpp
  src/consensus.cpp
  src/noise.cpp
  src/rules.cpp
  src/dataset.cpp
  src/engine.cpp
  src/serialization.cpp
  src/names.cpp
)
add_library(cubedagger::core ALIAS cubedagger_core)
target_include_directories(cubedagger_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# zlib (CRC-32 of policy files) is private: the core's public interface stays Eigen-only.
find_package(ZLIB REQUIRED)
target_link_libraries(cubedagger_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE ZLIB::ZLIB)
target_compile_definitions(cubedagger_core PUBLIC
  CUBEDAGGER_VERSION="${PROJECT_VERSION}")
cubedagger_target_defaults(cubedagger_core)
# Eigen's memory layout depends on the instruction set (alignment of fixed-size members): every
# target that links the core must be compiled for the same one, so the flag travels with it.
if(CUBEDAGGER_NATIVE)
  target_compile_options(cubedagger_core PUBLIC -march=native)
endif()
