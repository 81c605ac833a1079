// Tests of core/src/rules.cpp: the named methods and each executed-action rule.

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "cubedagger/names.hpp"
#include "cubedagger/rules.hpp"

namespace cubedagger {
namespace {

constexpr int kHeads = 4;
constexpr int kDims = 3;

// A record whose K candidates sit at expert + offset + spread * (+-1 pattern), so that the
// agent's mean is exactly expert + offset and its spread exactly `spread`.
StepRecord make_record(double offset, double spread, bool has_expert = true) {
  StepRecord rec;
  rec.resize(kHeads, kDims, 2);
  rec.has_expert = has_expert;
  for (int i = 0; i < kDims; ++i) rec.expert_action[i] = 0.1 * (i + 1);
  for (int k = 0; k < kHeads; ++k) {
    const double sign = k % 2 == 0 ? 1.0 : -1.0;
    for (int i = 0; i < kDims; ++i) {
      rec.means(k, i) = rec.expert_action[i] + offset + spread * sign;
      rec.scales(k, i) = 0.02;
      rec.candidates(k, i) = rec.means(k, i);
    }
  }
  return rec;
}

void expect_weights_sum_to_one(const StepRecord& rec) {
  ASSERT_EQ(rec.weights.size(), kHeads + 1);
  EXPECT_NEAR(rec.weights.sum(), 1.0, 1e-12);
  EXPECT_GE(rec.weights.minCoeff(), 0.0);
  EXPECT_EQ(rec.rho.size(), kDims);
  EXPECT_EQ(rec.p.size(), kDims);
  for (int i = 0; i < kDims; ++i) {
    EXPECT_TRUE(std::isfinite(rec.rho[i]));
    EXPECT_GE(rec.p[i], 1.0);
  }
}

std::unique_ptr<ActionRule> rule_of(const std::string& name) {
  return make_rule(MethodConfig::by_name(name), ConsensusConfig{});
}

TEST(MethodConfig, EveryNameBuildsItsMethod) {
  const auto names = MethodConfig::names();
  ASSERT_EQ(names.size(), 9u);
  for (const std::string& n : names) {
    const MethodConfig m = MethodConfig::by_name(n);
    EXPECT_EQ(m.name, n);
    EXPECT_NO_THROW(m.validate());
    EXPECT_NO_THROW(make_rule(m, ConsensusConfig{}));
  }
  const MethodConfig ev1 = MethodConfig::by_name("EV1");
  EXPECT_EQ(ev1.rule, RuleKind::kSwitch);
  EXPECT_EQ(ev1.delta_bar, 1.0);
  EXPECT_EQ(ev1.sigma_bar, 0.1);
  EXPECT_FALSE(ev1.controlled);
  EXPECT_EQ(ev1.noise, NoiseKind::kNone);
  const MethodConfig ev2 = MethodConfig::by_name("EV2");
  EXPECT_EQ(ev2.rule, RuleKind::kSwitch);
  EXPECT_EQ(ev2.delta_bar, 0.1);
  EXPECT_FALSE(ev2.controlled);
  const MethodConfig c1 = MethodConfig::by_name("C1");
  EXPECT_EQ(c1.rule, RuleKind::kSwitch);
  EXPECT_EQ(c1.delta_bar, 0.1);
  EXPECT_TRUE(c1.controlled);
  EXPECT_EQ(c1.noise, NoiseKind::kNone);
  const MethodConfig c2 = MethodConfig::by_name("C2");
  EXPECT_EQ(c2.rule, RuleKind::kConsensus);
  EXPECT_TRUE(c2.controlled);
  EXPECT_EQ(c2.noise, NoiseKind::kNone);
  const MethodConfig c3 = MethodConfig::by_name("C3");
  EXPECT_EQ(c3.rule, RuleKind::kConsensus);
  EXPECT_TRUE(c3.controlled);
  EXPECT_EQ(c3.noise, NoiseKind::kRed);
  EXPECT_EQ(c3.noise_time_constant_s, 3.0);
  const MethodConfig bc = MethodConfig::by_name("BC");
  EXPECT_EQ(bc.rule, RuleKind::kExpertOnly);
  EXPECT_FALSE(bc.controlled);
  const MethodConfig dagger = MethodConfig::by_name("DAgger");
  EXPECT_EQ(dagger.rule, RuleKind::kMixture);
  EXPECT_EQ(dagger.dagger_beta0, 1.0);
  EXPECT_EQ(dagger.dagger_decay, 0.9);
  EXPECT_EQ(MethodConfig::by_name("HG-DAgger").rule, RuleKind::kGated);
  EXPECT_EQ(MethodConfig::by_name("Agent").rule, RuleKind::kAgentOnly);
  // The default MethodConfig is CubeDAgger.
  EXPECT_EQ(MethodConfig{}.rule, c3.rule);
}

TEST(MethodConfig, NamesMatchIgnoringCase) {
  EXPECT_EQ(MethodConfig::by_name("c3").name, "C3");
  EXPECT_EQ(MethodConfig::by_name("hg-dagger").name, "HG-DAgger");
  EXPECT_EQ(MethodConfig::by_name("DAGGER").name, "DAgger");
  EXPECT_EQ(MethodConfig::by_name("agent").name, "Agent");
}

TEST(MethodConfig, UnknownNameListsTheKnownOnes) {
  try {
    MethodConfig::by_name("C4");
    FAIL() << "C4 accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("C4"), std::string::npos) << what;
    for (const std::string& n : MethodConfig::names())
      EXPECT_NE(what.find(n), std::string::npos) << n << " missing from: " << what;
  }
  EXPECT_THROW(MethodConfig::by_name(""), std::invalid_argument);
}

TEST(MethodConfig, InvalidSettingsAreRefusedByMakeRule) {
  MethodConfig m = MethodConfig::by_name("C3");
  m.sigma_bar = 0;
  try {
    make_rule(m, ConsensusConfig{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sigma_bar"), std::string::npos) << e.what();
  }
  m = MethodConfig::by_name("EV1");
  m.delta_bar = -1;
  EXPECT_THROW(make_rule(m, ConsensusConfig{}), std::invalid_argument);
  m = MethodConfig::by_name("DAgger");
  m.dagger_decay = 1.5;
  EXPECT_THROW(make_rule(m, ConsensusConfig{}), std::invalid_argument);
  m.dagger_decay = 0.9;
  m.dagger_beta0 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(make_rule(m, ConsensusConfig{}), std::invalid_argument);
  ConsensusConfig c;
  c.itp_budget = 0;
  EXPECT_THROW(make_rule(MethodConfig::by_name("C2"), c), std::invalid_argument);
}

TEST(SwitchRule, AgentActsInsideBothThresholds) {
  const auto rule = rule_of("EV2");  // Delta_bar 0.1, sigma_bar 0.1
  EXPECT_EQ(rule->kind(), RuleKind::kSwitch);
  StepRecord rec = make_record(0.05, 0.05);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  for (int i = 0; i < kDims; ++i) {
    EXPECT_NEAR(rec.agent_action[i], rec.expert_action[i] + 0.05, 1e-15);
    EXPECT_EQ(rec.executed[i], rec.agent_action[i]);
  }
  for (int k = 0; k < kHeads; ++k) EXPECT_DOUBLE_EQ(rec.weights[k], 1.0 / kHeads);
  EXPECT_EQ(rec.weights[kHeads], 0.0);
  expect_weights_sum_to_one(rec);
}

TEST(SwitchRule, DefaultGatesAreEnsembleDAggers) {
  const auto rule = rule_of("EV2");  // Delta_bar 0.1, sigma_bar 0.1, GateNorm::kEnsembleDAgger
  EXPECT_EQ(MethodConfig::by_name("EV2").gate_norm, GateNorm::kEnsembleDAgger);
  // The discrepancy is the Euclidean norm of the whole vector: 0.057 in each of the 3 dimensions
  // is 0.0987 (agent), 0.058 is 0.1005 (expert), although every single dimension is far inside.
  StepRecord rec = make_record(0.057, 0.0);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  rec = make_record(0.058, 0.0);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  for (int i = 0; i < kDims; ++i) EXPECT_EQ(rec.executed[i], rec.expert_action[i]);
  EXPECT_EQ(rec.weights[kHeads], 1.0);
  expect_weights_sum_to_one(rec);
  // The uncertainty is the root of the member variance averaged over the dimensions: a spread
  // of 0.15 in one dimension only is sqrt(0.15^2 / 3) = 0.087 (agent); 0.101 in every
  // dimension is 0.101 (expert).
  rec = make_record(0.0, 0.0);
  for (int k = 0; k < kHeads; ++k) rec.candidates(k, 1) += (k % 2 ? -1 : 1) * 0.15;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  rec = make_record(0.0, 0.101);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  rec = make_record(0.0, 0.099);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
}

TEST(SwitchRule, MaxNormGatesAreSelectable) {
  MethodConfig m = MethodConfig::by_name("EV2");
  m.gate_norm = GateNorm::kMax;
  const auto rule = make_rule(m, ConsensusConfig{});
  // 0.058 in every dimension passes the max norm (it fails the Euclidean one above).
  StepRecord rec = make_record(0.058, 0.0);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  // Just inside and just outside Delta_bar in one dimension only.
  rec = make_record(0.0, 0.01);
  for (int k = 0; k < kHeads; ++k) rec.candidates(k, 2) += 0.0999;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  for (int k = 0; k < kHeads; ++k) rec.candidates(k, 2) += 0.0002;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  // The spread criterion: 0.099 passes, 0.101 in a single dimension fails (it passes the
  // averaged variance).
  rec = make_record(0.0, 0.0);
  for (int k = 0; k < kHeads; ++k) rec.candidates(k, 1) += (k % 2 ? -1 : 1) * 0.099;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  rec = make_record(0.0, 0.0);
  for (int k = 0; k < kHeads; ++k) rec.candidates(k, 1) += (k % 2 ? -1 : 1) * 0.101;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  rule_of("EV2")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
}

TEST(SwitchRule, GateNormAndDeploymentNames) {
  EXPECT_EQ(gate_norm_from("EnsembleDAgger"), GateNorm::kEnsembleDAgger);
  EXPECT_EQ(gate_norm_from("max"), GateNorm::kMax);
  EXPECT_STREQ(to_string(GateNorm::kMax), "max");
  EXPECT_STREQ(to_string(GateNorm::kEnsembleDAgger), "ensembledagger");
  EXPECT_THROW(gate_norm_from("l1"), std::invalid_argument);
  EXPECT_EQ(deployment_from("mean"), Deployment::kMean);
  EXPECT_EQ(deployment_from("Consensus"), Deployment::kConsensus);
  EXPECT_STREQ(to_string(Deployment::kMean), "mean");
  EXPECT_STREQ(to_string(Deployment::kConsensus), "consensus");
  try {
    deployment_from("median");
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("median"), std::string::npos) << what;
    EXPECT_NE(what.find("mean"), std::string::npos) << what;
    EXPECT_NE(what.find("consensus"), std::string::npos) << what;
  }
}

TEST(SwitchRule, EV1ToleratesLargerGapsThanEV2) {
  StepRecord rec = make_record(0.5, 0.05);
  rule_of("EV1")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  rule_of("EV2")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  rule_of("C1")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  rec = make_record(1.01, 0.05);
  rule_of("EV1")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
}

TEST(SwitchRule, NonFiniteAgentLeavesTheExpertInCharge) {
  StepRecord rec = make_record(0.0, 0.01);
  rec.candidates(1, 0) = std::numeric_limits<double>::quiet_NaN();
  rule_of("EV1")->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  EXPECT_EQ(rec.executed, rec.expert_action);
}

TEST(ConsensusRule, RunsTheConsensusWithTheExpert) {
  const auto rule = rule_of("C3");
  EXPECT_EQ(rule->kind(), RuleKind::kConsensus);
  StepRecord rec = make_record(0.3, 0.2);  // far, uncertain agent: the expert dominates
  rec.scales.setConstant(1.0);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kConsensus);
  expect_weights_sum_to_one(rec);
  EXPECT_GT(rec.weights[kHeads], 0.99);
  for (int i = 0; i < kDims; ++i) EXPECT_NEAR(rec.executed[i], rec.expert_action[i], 1e-6);
  // Same numbers as consensus_step itself.
  Vec w, rho, p, a;
  consensus_step(rec.candidates, rec.means, rec.scales, rec.expert_action.data(), 0.1,
                 ConsensusConfig{}, w, rho, p, a);
  EXPECT_EQ(a, rec.executed);
  EXPECT_EQ(w, rec.weights);
}

TEST(ExpertOnlyRule, BCAlwaysRunsTheExpert) {
  const auto rule = rule_of("BC");
  EXPECT_EQ(rule->kind(), RuleKind::kExpertOnly);
  for (double offset : {0.0, 0.05, 3.0}) {
    StepRecord rec = make_record(offset, 0.01);
    rule->decide(rec);
    EXPECT_EQ(rec.source, ActionSource::kExpert);
    EXPECT_EQ(rec.executed, rec.expert_action);
    EXPECT_EQ(rec.weights[kHeads], 1.0);
    expect_weights_sum_to_one(rec);
    for (int i = 0; i < kDims; ++i)
      EXPECT_NEAR(rec.agent_action[i], rec.expert_action[i] + offset, 1e-12);
  }
}

TEST(MixtureRule, DAggerBlendsWithBeta) {
  const auto rule = rule_of("DAgger");
  EXPECT_EQ(rule->kind(), RuleKind::kMixture);
  for (double beta : {1.0, 0.9, 0.5, 0.0}) {
    StepRecord rec = make_record(0.4, 0.1);
    rec.mixing_beta = beta;
    rule->decide(rec);
    EXPECT_EQ(rec.source, ActionSource::kMixture);
    for (int i = 0; i < kDims; ++i) {
      EXPECT_NEAR(rec.executed[i], beta * rec.expert_action[i] + (1 - beta) * rec.agent_action[i],
                  1e-15);
    }
    EXPECT_DOUBLE_EQ(rec.weights[kHeads], beta);
    expect_weights_sum_to_one(rec);
  }
  // Out-of-range beta is clamped; NaN counts as the expert.
  StepRecord rec = make_record(0.4, 0.1);
  rec.mixing_beta = 1.7;
  rule->decide(rec);
  EXPECT_EQ(rec.executed, rec.expert_action);
  rec.mixing_beta = std::numeric_limits<double>::quiet_NaN();
  rule->decide(rec);
  EXPECT_EQ(rec.executed, rec.expert_action);
}

TEST(GatedRule, HGDAggerFollowsTheGate) {
  const auto rule = rule_of("HG-DAgger");
  EXPECT_EQ(rule->kind(), RuleKind::kGated);
  StepRecord rec = make_record(0.7, 0.3);
  rec.gate = true;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kExpert);
  EXPECT_EQ(rec.executed, rec.expert_action);
  expect_weights_sum_to_one(rec);
  rec.gate = false;
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  EXPECT_EQ(rec.executed, rec.agent_action);
  EXPECT_EQ(rec.weights[kHeads], 0.0);
  expect_weights_sum_to_one(rec);
}

TEST(AgentOnlyRule, IgnoresTheExpert) {
  const auto rule = rule_of("Agent");
  EXPECT_EQ(rule->kind(), RuleKind::kAgentOnly);
  StepRecord rec = make_record(0.5, 0.05);
  rule->decide(rec);
  EXPECT_EQ(rec.source, ActionSource::kAgent);
  EXPECT_EQ(rec.weights[kHeads], 0.0);
  expect_weights_sum_to_one(rec);
  const Vec with_expert = rec.executed;
  // Moving the expert changes nothing.
  rec.expert_action.array() += 10.0;
  rule->decide(rec);
  EXPECT_EQ(rec.executed, with_expert);
  // The consensus of the K candidates alone, inside their range.
  Vec w, rho, p, a;
  consensus_step(rec.candidates, rec.means, rec.scales, nullptr, 0.1, ConsensusConfig{}, w, rho, p,
                 a);
  EXPECT_EQ(a, rec.executed);
  for (int i = 0; i < kDims; ++i) {
    EXPECT_GE(rec.executed[i], rec.candidates.col(i).minCoeff());
    EXPECT_LE(rec.executed[i], rec.candidates.col(i).maxCoeff());
  }
}

TEST(EveryRule, DeploysItsOwnWayWithoutAnExpert) {
  // EnsembleDAgger (EV1, EV2, C1) and the baselines deploy the ensemble mean; C2, C3 and Agent
  // the consensus of the agent's candidates.
  StepRecord reference = make_record(0.2, 0.05, /*has_expert=*/false);
  rule_of("Agent")->decide(reference);
  for (const std::string& name : MethodConfig::names()) {
    const MethodConfig m = MethodConfig::by_name(name);
    const bool mean = name == "EV1" || name == "EV2" || name == "C1" || name == "BC" ||
                      name == "DAgger" || name == "HG-DAgger";
    EXPECT_EQ(m.deployment, mean ? Deployment::kMean : Deployment::kConsensus) << name;
    StepRecord rec = make_record(0.2, 0.05, /*has_expert=*/false);
    rec.gate = true;
    rec.mixing_beta = 1.0;
    rule_of(name)->decide(rec);
    EXPECT_EQ(rec.source, ActionSource::kAgent) << name;
    EXPECT_EQ(rec.executed, mean ? rec.agent_action : reference.executed) << name;
    EXPECT_EQ(rec.weights[kHeads], 0.0) << name;
    expect_weights_sum_to_one(rec);
  }
  // The skewed candidates make the two deployments differ.
  StepRecord skew = make_record(0.0, 0.0, /*has_expert=*/false);
  skew.candidates(0, 0) += 0.5;
  MethodConfig ev2 = MethodConfig::by_name("EV2");
  make_rule(ev2, ConsensusConfig{})->decide(skew);
  const double mean0 = skew.executed[0];
  EXPECT_NEAR(mean0, skew.candidates.col(0).mean(), 1e-12);
  ev2.deployment = Deployment::kConsensus;
  make_rule(ev2, ConsensusConfig{})->decide(skew);
  EXPECT_NE(skew.executed[0], mean0);
}

TEST(EveryRule, ReusesTheSizedRecord) {
  for (const std::string& name : MethodConfig::names()) {
    const auto rule = rule_of(name);
    StepRecord rec = make_record(0.02, 0.02);
    rec.gate = true;
    const double* buffers[] = {rec.agent_action.data(), rec.weights.data(), rec.rho.data(),
                               rec.p.data(), rec.executed.data()};
    for (int t = 0; t < 3; ++t) {
      rule->decide(rec);
      rec.has_expert = !rec.has_expert;
    }
    const double* after[] = {rec.agent_action.data(), rec.weights.data(), rec.rho.data(),
                             rec.p.data(), rec.executed.data()};
    for (int b = 0; b < 5; ++b) EXPECT_EQ(buffers[b], after[b]) << name << " buffer " << b;
  }
}

TEST(EveryRule, RefusesAnUnsizedRecord) {
  StepRecord rec;
  try {
    rule_of("C3")->decide(rec);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("StepRecord::resize"), std::string::npos) << e.what();
  }
  rec = make_record(0.0, 0.1);
  rec.expert_action.resize(kDims + 1);
  EXPECT_THROW(rule_of("EV1")->decide(rec), std::invalid_argument);
}

TEST(RuleKind, Names) {
  EXPECT_STREQ(to_string(RuleKind::kSwitch), "switch");
  EXPECT_STREQ(to_string(RuleKind::kConsensus), "consensus");
  EXPECT_STREQ(to_string(RuleKind::kExpertOnly), "expert-only");
  EXPECT_STREQ(to_string(RuleKind::kMixture), "mixture");
  EXPECT_STREQ(to_string(RuleKind::kGated), "gated");
  EXPECT_STREQ(to_string(RuleKind::kAgentOnly), "agent-only");
}

// Every name of the one table reads back as its value (case ignored), for every enumeration.
template <class E>
void expect_names_round_trip() {
  for (const auto& n : enum_names(E{})) {
    EXPECT_EQ(enum_from_name<E>(n.name), n.value) << n.name;
    std::string upper = n.name;
    for (char& c : upper) c = char(std::toupper(static_cast<unsigned char>(c)));
    EXPECT_EQ(enum_from_name<E>(upper), n.value) << upper;
    EXPECT_STREQ(to_string(n.value), n.name);
  }
  EXPECT_FALSE(enum_from_name<E>("no-such-name").has_value());
}

TEST(EnumNames, OneTableReadsAndWrites) {
  expect_names_round_trip<RuleKind>();
  expect_names_round_trip<NoiseKind>();
  expect_names_round_trip<Activation>();
  expect_names_round_trip<OptimizerKind>();
  expect_names_round_trip<InputNormalization>();
  expect_names_round_trip<BiasCorrection>();
  expect_names_round_trip<GateNorm>();
  expect_names_round_trip<Deployment>();
  expect_names_round_trip<DisturbanceMode>();
  expect_names_round_trip<ActionSource>();
  EXPECT_EQ(activation_from_string("Swish"), Activation::kSilu);
  EXPECT_EQ(rule_from_string("Expert-Only"), RuleKind::kExpertOnly);
  try {
    noise_from_string("pink");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown noise 'pink': use none, white or red");
  }
  // The parsers of the departures read the same table, and name every choice when refusing.
  EXPECT_EQ(input_normalization_from_string("First-Epoch"), InputNormalization::kFirstEpoch);
  EXPECT_EQ(bias_correction_from_string("adaptive"), BiasCorrection::kAdaptive);
  EXPECT_EQ(gate_norm_from("MAX"), GateNorm::kMax);
  EXPECT_EQ(deployment_from("consensus"), Deployment::kConsensus);
  EXPECT_EQ(disturbance_mode_from("add"), DisturbanceMode::kAdd);
  try {
    gate_norm_from("l1");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("unknown gate norm 'l1': use ensembledagger or max (", 0),
              0u)
        << e.what();
  }
  try {
    input_normalization_from_string("always");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("use every-epoch, first-epoch or none"), std::string::npos)
        << e.what();
  }
  // The named multiplier learning-rate scales.
  EXPECT_EQ(multiplier_lr_scale_from_name("paper"), LossConfig::kPaperMultiplierLrScale);
  EXPECT_EQ(multiplier_lr_scale_from_name("Slow"), LossConfig::kSlowMultiplierLrScale);
  EXPECT_FALSE(multiplier_lr_scale_from_name("0.5").has_value());
  EXPECT_EQ(multiplier_lr_scale_names().size(), 2u);
}

}  // namespace
}  // namespace cubedagger
