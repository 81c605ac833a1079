# Fuzz targets, one per decoder. Each defines LLVMFuzzerTestOneInput. In the ordinary build
# (g++) replay_main.cpp replays the seed corpus in corpus/NAME through it, as a test. With
# -DCUBEDAGGER_FUZZ=ON and clang (scripts/fuzz.sh) they are libFuzzer binaries with
# AddressSanitizer, for real fuzzing. See docs/fuzzing.md.
find_package(HDF5 REQUIRED COMPONENTS C)

function(cubedagger_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp ${F_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
  cubedagger_target_defaults(fuzz_${name})
  if(CUBEDAGGER_FUZZ)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address)
  else()
    target_sources(fuzz_${name} PRIVATE replay_main.cpp)
    add_test(NAME fuzz_replay_${name}
             COMMAND fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS "fuzz" TIMEOUT 120)
  endif()
endfunction()

cubedagger_add_fuzzer(policy LIBS cubedagger::core)
# The dataset and SpaceMouse decoders are compiled in directly: their libraries bring the loop,
# the camera and the daemon client, which the fuzz build need not compile.
cubedagger_add_fuzzer(dataset
  SOURCES ${PROJECT_SOURCE_DIR}/session/src/dataset_io.cpp
  LIBS cubedagger::core)
target_include_directories(fuzz_dataset PRIVATE ${PROJECT_SOURCE_DIR}/session/include)
cubedagger_add_fuzzer(session LIBS cubedagger::record)
cubedagger_add_fuzzer(robomimic LIBS cubedagger::record)
cubedagger_add_fuzzer(json LIBS cubedagger::record)
cubedagger_add_fuzzer(link LIBS cubedagger::link)
cubedagger_add_fuzzer(spacemouse
  SOURCES ${PROJECT_SOURCE_DIR}/devices/input/src/spacemouse_config.cpp
  LIBS cubedagger::devices_common cubedagger::core)
target_include_directories(fuzz_spacemouse PRIVATE ${PROJECT_SOURCE_DIR}/devices/input/include)

if(NOT CUBEDAGGER_FUZZ)
  add_executable(fuzz_make_seeds make_seeds.cpp
    ${PROJECT_SOURCE_DIR}/session/src/dataset_io.cpp)
  target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/session/include)
  target_link_libraries(fuzz_make_seeds PRIVATE cubedagger::record cubedagger::link
    cubedagger::input)
  cubedagger_target_defaults(fuzz_make_seeds)
endif()

# A short real fuzzing run per target when clang's libFuzzer is installed (clang-14 and
# libclang-rt-14-dev, in packaging/build-depends.txt): scripts/fuzz.sh builds the targets with
# clang in its own folder and fuzzes each for a few seconds.
option(CUBEDAGGER_FUZZ_SHORT "Run scripts/fuzz.sh 5 as the test fuzz_short (needs clang-14)" OFF)
if(NOT CUBEDAGGER_FUZZ AND CUBEDAGGER_FUZZ_SHORT)
  find_program(CUBEDAGGER_CLANGXX NAMES clang++-14 clang++)
  find_file(CUBEDAGGER_LIBFUZZER libclang_rt.fuzzer-x86_64.a
    PATHS /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux /usr/lib/llvm-14/lib/clang/14/lib/linux
    NO_DEFAULT_PATH)
  if(CUBEDAGGER_CLANGXX AND CUBEDAGGER_LIBFUZZER)
    add_test(NAME fuzz_short COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh 5)
    set_tests_properties(fuzz_short PROPERTIES LABELS "fuzz" TIMEOUT 1200
      ENVIRONMENT "FUZZ_BUILD_DIR=${CMAKE_BINARY_DIR}/fuzz-clang")
  else()
    message(STATUS "clang's libFuzzer not found: no short fuzzing run in the tests")
  endif()
endif()
