#pragma once
// The one table of the names of the engine's enumerations (rules, noises, activations,
// optimisers, input normalisations, bias corrections, gate norms, deployments, disturbance modes,
// action sources) and of the named multiplier learning-rate scales: what the command line, the
// studio, the logs and the session files write and read.
// Reading matches ignoring case. Older spellings found in files are mapped by their readers
// (record/src/session_config.cpp), not here.

#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "cubedagger/disturbance_mode.hpp"
#include "cubedagger/engine.hpp"
#include "cubedagger/noise.hpp"
#include "cubedagger/optimizer.hpp"
#include "cubedagger/policy.hpp"
#include "cubedagger/rules.hpp"

namespace cubedagger {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

std::span<const EnumName<RuleKind>> enum_names(RuleKind);
std::span<const EnumName<NoiseKind>> enum_names(NoiseKind);
std::span<const EnumName<Activation>> enum_names(Activation);
std::span<const EnumName<OptimizerKind>> enum_names(OptimizerKind);
std::span<const EnumName<InputNormalization>> enum_names(InputNormalization);
std::span<const EnumName<BiasCorrection>> enum_names(BiasCorrection);
std::span<const EnumName<GateNorm>> enum_names(GateNorm);
std::span<const EnumName<Deployment>> enum_names(Deployment);
std::span<const EnumName<DisturbanceMode>> enum_names(DisturbanceMode);
std::span<const EnumName<ActionSource>> enum_names(ActionSource);

/// A named value of a numeric option (--multiplier-lr-scale paper|slow|X).
struct NamedValue {
  const char* name;
  double value;
};
std::span<const NamedValue> multiplier_lr_scale_names();
/// The scale named `name` (case ignored), or nothing (then the option is a number).
std::optional<double> multiplier_lr_scale_from_name(std::string_view name);

/// The value named `name` (case ignored), or nothing.
template <class E>
std::optional<E> enum_from_name(std::string_view name) {
  auto same = [](std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      char x = a[i], y = b[i];
      if (x >= 'A' && x <= 'Z') x = char(x - 'A' + 'a');
      if (y >= 'A' && y <= 'Z') y = char(y - 'A' + 'a');
      if (x != y) return false;
    }
    return true;
  };
  for (const auto& n : enum_names(E{}))
    if (same(n.name, name)) return n.value;
  return std::nullopt;
}

/// The name of `value` in its enumeration's table ("unknown" for a value the table lacks).
template <class E>
const char* enum_name(E value) {
  for (const auto& n : enum_names(E{}))
    if (n.value == value) return n.name;
  return "unknown";
}

/// "a, b or c": the names of an enumeration, for messages.
template <class E>
std::string enum_name_list() {
  std::string out;
  const auto names = enum_names(E{});
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].name;
  }
  return out;
}

/// The value named `name`; throws std::invalid_argument naming `what` and the known names.
RuleKind rule_from_string(const std::string& name);
NoiseKind noise_from_string(const std::string& name);

}  // namespace cubedagger
