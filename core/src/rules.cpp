// The executed-action rules: switching, consensus, expert-only, mixture, gated, agent-only.

#include "cubedagger/rules.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace cubedagger {

namespace {

std::string lower(const std::string& s) {
  std::string out = s;
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

MethodConfig make_method(const std::string& name) {
  MethodConfig m;
  m.name = name;
  m.delta_bar = 0.1;
  m.sigma_bar = 0.1;
  m.noise_time_constant_s = 3.0;
  m.controlled = false;
  m.noise = NoiseKind::kNone;
  m.gate_norm = GateNorm::kEnsembleDAgger;
  // EnsembleDAgger and the other baselines deploy the ensemble mean; only the conditions that
  // add the consensus (C2, C3) and the agent-only method deploy through it.
  m.deployment = Deployment::kMean;
  if (name == "EV1" || name == "EV2" || name == "C1") {
    m.rule = RuleKind::kSwitch;
    m.delta_bar = name == "EV1" ? 1.0 : 0.1;
    m.controlled = name == "C1";
  } else if (name == "C2" || name == "C3") {
    m.rule = RuleKind::kConsensus;
    m.controlled = true;
    m.noise = name == "C3" ? NoiseKind::kRed : NoiseKind::kNone;
    m.deployment = Deployment::kConsensus;
  } else if (name == "BC") {
    m.rule = RuleKind::kExpertOnly;
  } else if (name == "DAgger") {
    m.rule = RuleKind::kMixture;
    m.dagger_beta0 = 1.0;
    m.dagger_decay = 0.9;
  } else if (name == "HG-DAgger") {
    m.rule = RuleKind::kGated;
  } else {  // "Agent"
    m.rule = RuleKind::kAgentOnly;
    m.controlled = true;
    m.deployment = Deployment::kConsensus;
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Shared pieces of the rules.

void check_record(const StepRecord& rec) {
  const Eigen::Index heads = rec.candidates.rows();
  const Eigen::Index dims = rec.candidates.cols();
  if (heads < 1 || dims < 1 || rec.means.rows() != heads || rec.means.cols() != dims ||
      rec.scales.rows() != heads || rec.scales.cols() != dims ||
      (rec.has_expert && rec.expert_action.size() != dims)) {
    std::ostringstream err;
    err << "ActionRule: the step record is not sized consistently (candidates " << heads << " x "
        << dims << ", means " << rec.means.rows() << " x " << rec.means.cols() << ", scales "
        << rec.scales.rows() << " x " << rec.scales.cols() << ", expert action "
        << rec.expert_action.size() << "); call StepRecord::resize(K, |A|, |S|) first";
    throw std::invalid_argument(err.str());
  }
}

// a^pi = mean over heads of the candidates.
void agent_mean(StepRecord& rec) {
  const Eigen::Index heads = rec.candidates.rows();
  const Eigen::Index dims = rec.candidates.cols();
  rec.agent_action.resize(dims);
  for (Eigen::Index i = 0; i < dims; ++i) {
    double s = 0;
    for (Eigen::Index k = 0; k < heads; ++k) s += rec.candidates(k, i);
    rec.agent_action[i] = s / double(heads);
  }
}

void weights_uniform_heads(StepRecord& rec) {
  const Eigen::Index heads = rec.candidates.rows();
  rec.weights.resize(heads + 1);
  for (Eigen::Index k = 0; k < heads; ++k) rec.weights[k] = 1.0 / double(heads);
  rec.weights[heads] = 0.0;
}

void weights_expert(StepRecord& rec) {
  const Eigen::Index heads = rec.candidates.rows();
  rec.weights.resize(heads + 1);
  rec.weights.setZero();
  rec.weights[heads] = 1.0;
}

void act_expert(StepRecord& rec) {
  rec.executed.resize(rec.expert_action.size());
  rec.executed = rec.expert_action;
  rec.source = ActionSource::kExpert;
  weights_expert(rec);
}

void act_agent_mean(StepRecord& rec) {
  rec.executed.resize(rec.agent_action.size());
  rec.executed = rec.agent_action;
  rec.source = ActionSource::kAgent;
  weights_uniform_heads(rec);
}

// The informational shape of rules that do not run the consensus.
void report_shape(StepRecord& rec, const ConsensusConfig& consensus) {
  consensus_shape(rec.candidates, rec.has_expert ? rec.expert_action.data() : nullptr, rec.weights,
                  consensus.p_max, rec.rho, rec.p);
}

void agent_only_consensus(StepRecord& rec, double sigma_bar, const ConsensusConfig& consensus) {
  consensus_step(rec.candidates, rec.means, rec.scales, nullptr, sigma_bar, consensus, rec.weights,
                 rec.rho, rec.p, rec.executed);
  rec.source = ActionSource::kAgent;
}

// ---------------------------------------------------------------------------------------------

class RuleBase : public ActionRule {
 public:
  RuleBase(const MethodConfig& method, const ConsensusConfig& consensus)
      : method_(method), consensus_(consensus) {}

  void decide(StepRecord& rec) const final {
    check_record(rec);
    agent_mean(rec);
    if (!rec.has_expert) {
      if (method_.deployment == Deployment::kMean) {
        act_agent_mean(rec);
        report_shape(rec, consensus_);
      } else {
        agent_only_consensus(rec, method_.sigma_bar, consensus_);
      }
      return;
    }
    decide_with_expert(rec);
  }

 protected:
  virtual void decide_with_expert(StepRecord& rec) const = 0;
  MethodConfig method_;
  ConsensusConfig consensus_;
};

class SwitchRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kSwitch; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    const Eigen::Index heads = rec.candidates.rows();
    const Eigen::Index dims = rec.candidates.cols();
    const bool max_norm = method_.gate_norm == GateNorm::kMax;
    double gap = 0, spread = 0;
    for (Eigen::Index i = 0; i < dims; ++i) {
      const double m = rec.agent_action[i];
      double sq = 0;
      for (Eigen::Index k = 0; k < heads; ++k) {
        const double e = rec.candidates(k, i) - m;
        sq += e * e;
      }
      const double variance = sq / double(heads);  // (sigma^pi_i)^2, the paper's 1/K
      const double g = m - rec.expert_action[i];
      if (max_norm) {
        // NaN compares false and is kept, so that it keeps the expert in charge.
        const double ag = std::abs(g), s = std::sqrt(variance);
        gap = (ag > gap || std::isnan(ag)) ? ag : gap;
        spread = (s > spread || std::isnan(s)) ? s : spread;
      } else {
        gap += g * g;
        spread += variance;
      }
    }
    if (!max_norm) {
      gap = std::sqrt(gap);                       // ||a^pi - a||_2
      spread = std::sqrt(spread / double(dims));  // sqrt(mean_i (sigma^pi_i)^2)
    }
    // NaN fails both comparisons: the expert acts.
    if (gap <= method_.delta_bar && spread <= method_.sigma_bar) {
      act_agent_mean(rec);
    } else {
      act_expert(rec);
    }
    report_shape(rec, consensus_);
  }
};

class ConsensusRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kConsensus; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    consensus_step(rec.candidates, rec.means, rec.scales, rec.expert_action.data(),
                   method_.sigma_bar, consensus_, rec.weights, rec.rho, rec.p, rec.executed);
    rec.source = ActionSource::kConsensus;
  }
};

class ExpertOnlyRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kExpertOnly; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    act_expert(rec);
    report_shape(rec, consensus_);
  }
};

class MixtureRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kMixture; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    const Eigen::Index heads = rec.candidates.rows();
    const Eigen::Index dims = rec.candidates.cols();
    const double beta = std::isnan(rec.mixing_beta) ? 1.0 : std::clamp(rec.mixing_beta, 0.0, 1.0);
    rec.executed.resize(dims);
    for (Eigen::Index i = 0; i < dims; ++i) {
      rec.executed[i] = beta * rec.expert_action[i] + (1.0 - beta) * rec.agent_action[i];
    }
    rec.weights.resize(heads + 1);
    for (Eigen::Index k = 0; k < heads; ++k) rec.weights[k] = (1.0 - beta) / double(heads);
    rec.weights[heads] = beta;
    rec.source = ActionSource::kMixture;
    report_shape(rec, consensus_);
  }
};

class GatedRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kGated; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    if (rec.gate) {
      act_expert(rec);
    } else {
      act_agent_mean(rec);
    }
    report_shape(rec, consensus_);
  }
};

class AgentOnlyRule final : public RuleBase {
 public:
  using RuleBase::RuleBase;
  RuleKind kind() const override { return RuleKind::kAgentOnly; }

 protected:
  void decide_with_expert(StepRecord& rec) const override {
    agent_only_consensus(rec, method_.sigma_bar, consensus_);
  }
};

}  // namespace

std::vector<std::string> MethodConfig::names() {
  return {"EV1", "EV2", "C1", "C2", "C3", "BC", "DAgger", "HG-DAgger", "Agent"};
}

MethodConfig MethodConfig::by_name(const std::string& name) {
  const std::string key = lower(name);
  for (const std::string& known : names()) {
    if (lower(known) == key) return make_method(known);
  }
  std::ostringstream err;
  err << "Unknown method '" << name << "'; known methods are:";
  for (const std::string& known : names()) err << ' ' << known;
  err << " (case does not matter)";
  throw std::invalid_argument(err.str());
}

void MethodConfig::validate() const {
  std::ostringstream err;
  const auto rule_id = static_cast<int>(rule);
  if (rule_id < 0 || rule_id > static_cast<int>(RuleKind::kAgentOnly))
    err << "rule " << rule_id << " is unknown; ";
  if (!(delta_bar >= 0) || !std::isfinite(delta_bar))
    err << "delta_bar is " << delta_bar << " but must be a number >= 0 (EV1 uses 1, EV2 0.1); ";
  if (!(sigma_bar > 0) || !std::isfinite(sigma_bar))
    err << "sigma_bar is " << sigma_bar << " but must be a positive number (the paper uses 0.1); ";
  if (noise == NoiseKind::kRed && std::isnan(noise_time_constant_s))
    err << "noise_time_constant_s is NaN; give T in seconds (the paper uses 3); ";
  if (!(dagger_beta0 >= 0 && dagger_beta0 <= 1))
    err << "dagger_beta0 is " << dagger_beta0 << " but must lie in [0, 1]; ";
  if (static_cast<int>(gate_norm) > static_cast<int>(GateNorm::kMax))
    err << "gate_norm " << static_cast<int>(gate_norm) << " is unknown; ";
  if (static_cast<int>(deployment) > static_cast<int>(Deployment::kConsensus))
    err << "deployment " << static_cast<int>(deployment) << " is unknown; ";
  if (!(dagger_decay >= 0 && dagger_decay <= 1))
    err << "dagger_decay is " << dagger_decay << " but must lie in [0, 1]; ";
  const std::string s = err.str();
  if (!s.empty()) {
    throw std::invalid_argument("Method '" + name + "': " + s.substr(0, s.size() - 2));
  }
}

std::unique_ptr<ActionRule> make_rule(const MethodConfig& method,
                                      const ConsensusConfig& consensus) {
  method.validate();
  consensus.validate();
  switch (method.rule) {
    case RuleKind::kSwitch:
      return std::make_unique<SwitchRule>(method, consensus);
    case RuleKind::kConsensus:
      return std::make_unique<ConsensusRule>(method, consensus);
    case RuleKind::kExpertOnly:
      return std::make_unique<ExpertOnlyRule>(method, consensus);
    case RuleKind::kMixture:
      return std::make_unique<MixtureRule>(method, consensus);
    case RuleKind::kGated:
      return std::make_unique<GatedRule>(method, consensus);
    case RuleKind::kAgentOnly:
      return std::make_unique<AgentOnlyRule>(method, consensus);
  }
  throw std::invalid_argument("make_rule: unknown rule kind");
}

}  // namespace cubedagger
