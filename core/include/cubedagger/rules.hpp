#pragma once
// The executed-action rules under the paper's names (EV1, EV2, C1, C2, C3) and the baselines
// (BC, DAgger, HG-DAgger, agent-only deployment), as interchangeable strategies.

#include <memory>
#include <string>
#include <vector>

#include "cubedagger/consensus.hpp"
#include "cubedagger/noise.hpp"
#include "cubedagger/types.hpp"

namespace cubedagger {

enum class RuleKind : std::uint8_t {
  kSwitch = 0,      ///< EnsembleDAgger: agent if its discrepancy <= Delta_bar and its
                    ///< uncertainty <= sigma_bar, else expert (see GateNorm)
  kConsensus = 1,   ///< CubeDAgger's Lp consensus over K agent candidates and the expert
  kExpertOnly = 2,  ///< BC: the expert always acts
  kMixture = 3,     ///< DAgger: a^c = beta a + (1 - beta) a^pi, beta annealed per episode
  kGated = 4,       ///< HG-DAgger: the expert acts while its gate signal is held
  kAgentOnly = 5,   ///< deployment: consensus over the K agent candidates alone
};
const char* to_string(RuleKind k);

/// How the switching rule reduces its two per-dimension criteria to one number each.
///
/// The paper gives sigma^pi_i = sqrt(K^-1 sum_k (a^pi_i - a^pi_ki)^2) per dimension and the
/// safety set |a - a^pi| <= Delta_bar and sigma^pi <= sigma_bar with the original's squares
/// dropped, but not the norm over dimensions. Where it is silent we follow EnsembleDAgger-style
/// code (ThriftyDAgger): the discrepancy is a norm of the whole action vector and the uncertainty
/// is the member variance averaged over the dimensions; the paper's dropped squares make them
///   discrepancy = ||a^pi - a||_2 = sqrt(sum_i (a^pi_i - a_i)^2),
///   uncertainty = sqrt(mean_i (sigma^pi_i)^2).
enum class GateNorm : std::uint8_t {
  kEnsembleDAgger = 0,  ///< the default: Euclidean discrepancy, root of the mean variance
  kMax = 1,             ///< departure: max_i |a^pi_i - a_i| and max_i sigma^pi_i
};
const char* to_string(GateNorm g);
/// "ensembledagger" or "max"; throws std::invalid_argument naming both otherwise.
GateNorm gate_norm_from(const std::string& name);

/// What acts when the agent is deployed alone (no expert), i.e. the trained policy.
enum class Deployment : std::uint8_t {
  kMean = 0,       ///< a^pi = the mean over the heads (EnsembleDAgger's own deployment)
  kConsensus = 1,  ///< the Lp consensus over the K agent candidates (CubeDAgger)
};
const char* to_string(Deployment d);
/// "mean" or "consensus"; throws std::invalid_argument naming both otherwise.
Deployment deployment_from(const std::string& name);

/// A named method: which rule decides a^c, which loss trains the policy, which noise explores.
struct MethodConfig {
  std::string name = "C3";
  RuleKind rule = RuleKind::kConsensus;
  bool controlled = true;  ///< controlled ensemble uncertainty in the loss (C1)
  NoiseKind noise = NoiseKind::kRed;
  double delta_bar = 0.1;                          ///< switching threshold on |a - a^pi|
  double sigma_bar = 0.1;                          ///< threshold of the ensemble uncertainty
  double noise_time_constant_s = 3.0;              ///< T of the red noise
  double dagger_beta0 = 1.0;                       ///< DAgger: beta at episode 0
  double dagger_decay = 0.9;                       ///< DAgger: beta = beta0 * decay^episode
  GateNorm gate_norm = GateNorm::kEnsembleDAgger;  ///< the switching rule's norms (kSwitch)
  Deployment deployment = Deployment::kConsensus;  ///< the trained policy acting alone

  /// EV1, EV2, C1, C2, C3, BC, DAgger, HG-DAgger, Agent (matched ignoring case; `name` of the
  /// result is the canonical spelling). Throws std::invalid_argument naming the known methods
  /// when `name` is unknown.
  ///   EV1        switch, Delta_bar 1, sigma_bar 0.1, plain NLL, no noise, deployed as the mean
  ///   EV2        switch, Delta_bar 0.1
  ///   C1         EV2 + controlled uncertainty (still deployed as the mean)
  ///   C2         C1 + consensus (in data collection and in deployment)
  ///   C3         C2 + red noise (T = 3 s): CubeDAgger
  ///   BC         the expert always acts, plain NLL, deployed as the mean
  ///   DAgger     mixture, beta = beta0 * decay^episode (1 and 0.9), plain NLL, mean
  ///   HG-DAgger  gated by the expert's takeover signal, plain NLL, mean
  ///   Agent      the agent's consensus over its K candidates acts (the expert only labels),
  ///              controlled uncertainty as in C2, no noise
  /// Every switching method uses GateNorm::kEnsembleDAgger.
  static MethodConfig by_name(const std::string& name);
  static std::vector<std::string> names();
  /// Throws std::invalid_argument naming the bad field and its allowed range.
  void validate() const;
};

/// Decides the executed action of one step. Reads from `rec`: has_expert, expert_action, means,
/// scales, noise, candidates, gate, mixing_beta. Writes: agent_action, weights (K+1), rho, p,
/// executed and source. Must not allocate once `rec` is sized.
///
/// Every rule writes agent_action = a^pi, the mean over heads of the candidates. Without an
/// expert (rec.has_expert false) every rule deploys the agent alone (source kAgent): a^pi with
/// uniform weights when method.deployment is kMean, else the agent-only consensus.
/// With an expert:
/// - kSwitch: a^pi when discrepancy <= Delta_bar and uncertainty <= sigma_bar (GateNorm gives
///   both, from sigma^pi_i = sqrt(mean_k (a^pi_i - a^pi_ki)^2)), else a; NaN keeps the expert.
///   weights: uniform over the heads when the agent acts, one-hot on the expert otherwise (for
///   display);
/// - kConsensus: consensus_step over the K candidates and the expert (source kConsensus);
/// - kExpertOnly: a, weights one-hot on the expert;
/// - kMixture: beta a + (1 - beta) a^pi with beta = rec.mixing_beta clamped to [0, 1] (NaN counts
///   as 1); weights beta on the expert and (1 - beta) / K on each head; source kMixture;
/// - kGated: a while rec.gate is held (weights one-hot on the expert), else a^pi (uniform);
/// - kAgentOnly: the agent-only consensus even when an expert is present (weights[K] = 0).
/// For the rules that do not run the consensus, rho and p describe the candidates and the
/// expert under the weights reported (informational).
/// Throws std::invalid_argument when the record's buffers disagree in size (a sizing bug).
class ActionRule {
 public:
  virtual ~ActionRule() = default;
  virtual void decide(StepRecord& rec) const = 0;
  virtual RuleKind kind() const = 0;
};

/// Validates both configurations (std::invalid_argument) and builds the rule of method.rule.
/// Rules hold no per-step state; scratch memory is per thread and sized on first use.
std::unique_ptr<ActionRule> make_rule(const MethodConfig& method, const ConsensusConfig& consensus);

}  // namespace cubedagger
