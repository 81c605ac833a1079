#include "cubedagger/core_info.hpp"

#include <dlfcn.h>

#include <Eigen/Core>

namespace cubedagger {

std::string core_simd_instruction_sets() { return Eigen::SimdInstructionSetsInUse(); }

std::string core_library_path() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&core_simd_instruction_sets), &info) == 0 ||
      info.dli_fname == nullptr)
    return {};
  return info.dli_fname;
}

}  // namespace cubedagger
