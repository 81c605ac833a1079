// The names of the engine's enumerations, in one place.

#include "cubedagger/names.hpp"

#include <cctype>
#include <stdexcept>

namespace cubedagger {
namespace {

constexpr EnumName<RuleKind> kRules[] = {
    {RuleKind::kSwitch, "switch"},
    {RuleKind::kConsensus, "consensus"},
    {RuleKind::kExpertOnly, "expert-only"},
    {RuleKind::kMixture, "mixture"},
    {RuleKind::kGated, "gated"},
    {RuleKind::kAgentOnly, "agent-only"},
};
constexpr EnumName<NoiseKind> kNoises[] = {
    {NoiseKind::kNone, "none"}, {NoiseKind::kWhite, "white"}, {NoiseKind::kRed, "red"}};
constexpr EnumName<Activation> kActivations[] = {{Activation::kRelu, "relu"},
                                                 {Activation::kTanh, "tanh"},
                                                 {Activation::kElu, "elu"},
                                                 {Activation::kSilu, "silu"}};
constexpr EnumName<OptimizerKind> kOptimizers[] = {{OptimizerKind::kAdaTerm, "adaterm"},
                                                   {OptimizerKind::kAdam, "adam"}};

template <class E>
const char* name_of(E value) {
  for (const auto& n : enum_names(E{}))
    if (n.value == value) return n.name;
  return "unknown";
}

template <class E>
E parse_or_throw(const std::string& name, const char* what) {
  if (auto v = enum_from_name<E>(name)) return *v;
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "': use " +
                              enum_name_list<E>());
}

}  // namespace

std::span<const EnumName<RuleKind>> enum_names(RuleKind) { return kRules; }
std::span<const EnumName<NoiseKind>> enum_names(NoiseKind) { return kNoises; }
std::span<const EnumName<Activation>> enum_names(Activation) { return kActivations; }
std::span<const EnumName<OptimizerKind>> enum_names(OptimizerKind) { return kOptimizers; }

const char* to_string(RuleKind k) { return name_of(k); }
const char* to_string(NoiseKind k) { return name_of(k); }
const char* to_string(Activation a) { return name_of(a); }
const char* to_string(OptimizerKind k) { return name_of(k); }

RuleKind rule_from_string(const std::string& name) {
  return parse_or_throw<RuleKind>(name, "rule");
}
NoiseKind noise_from_string(const std::string& name) {
  return parse_or_throw<NoiseKind>(name, "noise");
}
Activation activation_from_string(const std::string& name) {
  if (auto v = enum_from_name<Activation>(name)) return *v;
  std::string lower = name;
  for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "swish") return Activation::kSilu;  // SiLU's other name: read, never written
  return parse_or_throw<Activation>(name, "activation");
}
OptimizerKind optimizer_from_string(const std::string& name) {
  return parse_or_throw<OptimizerKind>(name, "optimizer");
}

}  // namespace cubedagger
