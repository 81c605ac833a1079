find_package(GTest REQUIRED)

# cubedagger_add_test(<name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>]
#                     [ENV <VAR=value...>] [TIMEOUT <s>])
# One GoogleTest executable registered with CTest as a single test named <name>.
function(cubedagger_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS;ENV" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CUBEDAGGER_RESOURCE_DIR="${CUBEDAGGER_SOURCE_RESOURCE_DIR}"
    CUBEDAGGER_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  cubedagger_target_defaults(${name})
  add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}"
    ENVIRONMENT "${T_ENV}")
endfunction()

add_subdirectory(core)
foreach(area devices sim teachers vision session record app ui packaging cluster fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()

# The tree follows its one .clang-format.
add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
set_tests_properties(format_check PROPERTIES LABELS "style" TIMEOUT 120)
# Every include goes down the layers: app -> ui -> the rooms -> core (docs/architecture.md).
add_test(NAME layering_check COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh)
set_tests_properties(layering_check PROPERTIES LABELS "style" TIMEOUT 120)
