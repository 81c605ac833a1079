#pragma once
// What the loaded learning engine was built for. The package carries the core once per x86-64
// level (core/CMakeLists.txt) and the dynamic loader picks one at run time, so a program asks the
// library itself which instruction sets its kernels use, not its own compiler settings.
#include <string>

namespace cubedagger {

/// Eigen's SimdInstructionSetsInUse() as compiled into libcubedagger_core, e.g. "SSE, SSE2" for
/// the baseline build or "AVX512, FMA, AVX2, AVX, ..." for the x86-64-v4 one.
std::string core_simd_instruction_sets();
/// The file the running process loaded the core from (empty when it cannot be told).
std::string core_library_path();

}  // namespace cubedagger
