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

constexpr EnumName<InputNormalization> kInputNormalizations[] = {
    {InputNormalization::kEveryEpoch, "every-epoch"},
    {InputNormalization::kFirstEpoch, "first-epoch"},
    {InputNormalization::kNone, "none"}};
constexpr EnumName<BiasCorrection> kBiasCorrections[] = {{BiasCorrection::kStep, "step"},
                                                         {BiasCorrection::kAdaptive, "adaptive"}};
constexpr EnumName<GateNorm> kGateNorms[] = {{GateNorm::kEnsembleDAgger, "ensembledagger"},
                                             {GateNorm::kMax, "max"}};
constexpr EnumName<Deployment> kDeployments[] = {{Deployment::kMean, "mean"},
                                                 {Deployment::kConsensus, "consensus"}};
constexpr EnumName<DisturbanceMode> kDisturbanceModes[] = {{DisturbanceMode::kReplace, "replace"},
                                                           {DisturbanceMode::kAdd, "add"}};
constexpr EnumName<ActionSource> kActionSources[] = {{ActionSource::kExpert, "expert"},
                                                     {ActionSource::kAgent, "agent"},
                                                     {ActionSource::kConsensus, "consensus"},
                                                     {ActionSource::kMixture, "mixture"}};
constexpr NamedValue kMultiplierLrScales[] = {{"paper", LossConfig::kPaperMultiplierLrScale},
                                              {"slow", LossConfig::kSlowMultiplierLrScale}};

// `meaning` (optional) says what the names stand for.
template <class E>
E parse_or_throw(const std::string& name, const char* what, const char* meaning = nullptr) {
  if (auto v = enum_from_name<E>(name)) return *v;
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "': use " +
                              enum_name_list<E>() +
                              (meaning ? " (" + std::string(meaning) + ")" : std::string()));
}

}  // namespace

std::span<const EnumName<RuleKind>> enum_names(RuleKind) { return kRules; }
std::span<const EnumName<NoiseKind>> enum_names(NoiseKind) { return kNoises; }
std::span<const EnumName<Activation>> enum_names(Activation) { return kActivations; }
std::span<const EnumName<OptimizerKind>> enum_names(OptimizerKind) { return kOptimizers; }
std::span<const EnumName<InputNormalization>> enum_names(InputNormalization) {
  return kInputNormalizations;
}
std::span<const EnumName<BiasCorrection>> enum_names(BiasCorrection) { return kBiasCorrections; }
std::span<const EnumName<GateNorm>> enum_names(GateNorm) { return kGateNorms; }
std::span<const EnumName<Deployment>> enum_names(Deployment) { return kDeployments; }
std::span<const EnumName<DisturbanceMode>> enum_names(DisturbanceMode) { return kDisturbanceModes; }
std::span<const EnumName<ActionSource>> enum_names(ActionSource) { return kActionSources; }
std::span<const NamedValue> multiplier_lr_scale_names() { return kMultiplierLrScales; }

std::optional<double> multiplier_lr_scale_from_name(std::string_view name) {
  std::string lower(name);
  for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const NamedValue& n : kMultiplierLrScales)
    if (lower == n.name) return n.value;
  return std::nullopt;
}

const char* to_string(RuleKind k) { return enum_name(k); }
const char* to_string(NoiseKind k) { return enum_name(k); }
const char* to_string(Activation a) { return enum_name(a); }
const char* to_string(OptimizerKind k) { return enum_name(k); }
const char* to_string(InputNormalization n) { return enum_name(n); }
const char* to_string(BiasCorrection b) { return enum_name(b); }
const char* to_string(GateNorm g) { return enum_name(g); }
const char* to_string(Deployment d) { return enum_name(d); }
const char* to_string(DisturbanceMode m) { return enum_name(m); }
const char* to_string(ActionSource s) { return enum_name(s); }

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

InputNormalization input_normalization_from_string(const std::string& name) {
  return parse_or_throw<InputNormalization>(
      name, "input normalisation",
      "every-epoch = re-fitted before every epoch, first-epoch = fitted once, none = the paper's");
}
BiasCorrection bias_correction_from_string(const std::string& name) {
  return parse_or_throw<BiasCorrection>(name, "bias correction",
                                        "step = the paper's AdaTerm, adaptive = adabias_corr");
}
GateNorm gate_norm_from(const std::string& name) {
  return parse_or_throw<GateNorm>(name, "gate norm",
                                  "ensembledagger = Euclidean discrepancy and root mean variance, "
                                  "the default; max = max norm over dimensions");
}
Deployment deployment_from(const std::string& name) {
  return parse_or_throw<Deployment>(name, "deployment",
                                    "mean = the ensemble mean, EnsembleDAgger's; consensus = the "
                                    "Lp consensus over the agent's candidates, CubeDAgger's");
}
DisturbanceMode disturbance_mode_from(const std::string& name) {
  return parse_or_throw<DisturbanceMode>(name, "disturbance mode",
                                         "replace = the disturbance replaces the action entry, "
                                         "the default; add = it is added to the entry");
}

}  // namespace cubedagger
