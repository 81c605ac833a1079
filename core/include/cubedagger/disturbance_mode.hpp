#pragma once
// How the robustness evaluation's disturbance acts on an action entry (sim/tasks'
// apply_disturbance; the paper does not say which, so both are implemented and measured). Its
// names are in the one table (cubedagger/names.hpp).

#include <cstdint>
#include <string>

namespace cubedagger {

enum class DisturbanceMode : std::uint8_t {
  kReplace = 0,  ///< a_i = u (the default)
  kAdd = 1,      ///< a_i = a_i + u
};
const char* to_string(DisturbanceMode m);
/// "replace" or "add"; throws std::invalid_argument naming both otherwise.
DisturbanceMode disturbance_mode_from(const std::string& name);

}  // namespace cubedagger
