cmake_minimum_required(VERSION 3.25)
project(CubeDAggerStudio VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every build is for Debian's x86-64 baseline unless asked otherwise: the package runs on any
# x86-64 machine, and its learning engine comes in x86-64-v2/v3/v4 builds that the loader picks
# at run time (core/CMakeLists.txt). -march=native is an opt-in for local measurements only; a
# package must never be built with it.
option(CUBEDAGGER_NATIVE "Optimise every target for the build machine's CPU (-march=native; local builds only, never for a package)" OFF)
option(CUBEDAGGER_BUILD_TESTS "Build the test suite" ON)
option(CUBEDAGGER_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(CUBEDAGGER_BUILD_GUI "Build the Qt operator GUI" ON)
option(CUBEDAGGER_FUZZ "Build the fuzz targets (tests/fuzz) as libFuzzer binaries (clang only)" OFF)

include(cmake/CubeDAggerOptions.cmake)
if(CUBEDAGGER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CUBEDAGGER_FUZZ needs clang (CXX=clang++-14); scripts/fuzz.sh sets it up")
  endif()
  # Coverage for libFuzzer and AddressSanitizer in every library the fuzz targets link.
  add_compile_options(-fsanitize=address,fuzzer-no-link -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address)
endif()

# Where the package puts its private library (the learning engine) and how the programs find it:
# relative to their own location, so that an unpacked package runs where it lies.
set(CUBEDAGGER_INSTALL_PRIVATE_LIBDIR "lib/${CMAKE_LIBRARY_ARCHITECTURE}/cubedagger-studio")
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CUBEDAGGER_INSTALL_PRIVATE_LIBDIR}")
# Eigen's alignment, the same for every x86-64 level (see core/CMakeLists.txt): 64 bytes, the
# x86-64-v4 core's AVX-512 packet. Eigen's vectorised loops start their packets at the first
# address aligned to one, so with 32-byte heap blocks two copies of one tensor could be summed in
# another order by the v4 core, and a run would depend on where malloc put its buffers
# (Trainer.OptimizerStateOfBothGroupsRoundTrips failed on it). The baseline's and v2's 16-byte
# and v3's 32-byte packets start at the same place either way.
set(CUBEDAGGER_EIGEN_ALIGN_BYTES 64)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(core)
# The rooms above core, each a library with its own include/cubedagger/<room>/ (docs/architecture.md):
# the hardware, the simulated world, the teachers, vision, the session runtime and storage.
foreach(room devices vision sim teachers session record)
  add_subdirectory(${room})
endforeach()
add_subdirectory(app)
if(CUBEDAGGER_BUILD_GUI)
  add_subdirectory(ui)
endif()
if(CUBEDAGGER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CUBEDAGGER_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
add_subdirectory(packaging)
