# The study's cluster paths (scripts/cluster): a real Slurm with two emulated nodes, and GNU
# parallel, each on a tiny pendulum study, checking that runs are neither duplicated nor lost.
if(NOT TARGET cubedagger)
  return()
endif()

foreach(path slurm parallel)
  add_test(NAME cluster_${path}_study
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_${path}_study.sh)
  set_tests_properties(cluster_${path}_study PROPERTIES
    LABELS "cluster"
    TIMEOUT 240
    ENVIRONMENT "CUBEDAGGER_EXE=$<TARGET_FILE:cubedagger>;CUBEDAGGER_RESOURCE_DIR=${CUBEDAGGER_SOURCE_RESOURCE_DIR}")
endforeach()
