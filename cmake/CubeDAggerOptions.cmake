# Warnings-as-errors and optimisation flags for the project's own targets only.
# Call cubedagger_target_defaults(<target>) on every target defined in this repository.
function(cubedagger_target_defaults target)
  # GCC 12 reports false maybe-uninitialized positives inside its own AVX-512 intrinsics headers
  # (and, at -O2, uninitialized ones) when Eigen inlines them; they are not in our code, so those
  # warnings are not fatal.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror
    -Wno-error=deprecated-declarations -Wno-maybe-uninitialized -Wno-error=uninitialized)
  if(CUBEDAGGER_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
  if(CUBEDAGGER_FUZZ)
    # The fuzz build is a diagnostic build with another compiler (clang): its warnings are shown,
    # not fatal; the g++ build keeps them errors.
    target_compile_options(${target} PRIVATE -Wno-error)
  endif()
  target_compile_definitions(${target} PRIVATE EIGEN_NO_DEBUG $<$<CONFIG:Release>:NDEBUG>)
endfunction()

# The directory where resources (MJCF models, weights, icons) are found at run time.
set(CUBEDAGGER_SOURCE_RESOURCE_DIR "${PROJECT_SOURCE_DIR}/resources")
set(CUBEDAGGER_INSTALL_RESOURCE_DIR "share/cubedagger-studio")
