#include "cubedagger/record/session_config.hpp"

#include <cstdint>
#include <limits>
#include <stdexcept>

#include "cubedagger/names.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {
namespace {

// Names in session files come from the engine's one name table (cubedagger/names.hpp). Files
// written before that table existed spelled two rules with an underscore; this is the one place
// that maps old spellings.
std::string current_spelling(const std::string& name) {
  if (name == "expert_only") return "expert-only";
  if (name == "agent_only") return "agent-only";
  return name;
}

template <class E>
E name_from(const std::string& s, const char* member) {
  if (auto v = enum_from_name<E>(current_spelling(s))) return *v;
  throw std::runtime_error(std::string(member) + ": unknown name '" + s +
                           "' (known: " + enum_name_list<E>() + ")");
}

void read(const Json& j, const char* key, double& v, const std::string& where) {
  if (j.contains(key)) v = json_number(j[key], where + "." + key);
}
void read(const Json& j, const char* key, int& v, const std::string& where) {
  if (!j.contains(key)) return;
  const std::int64_t i = json_int(j[key], where + "." + key);
  if (i < std::numeric_limits<int>::min() || i > std::numeric_limits<int>::max())
    throw std::runtime_error(where + "." + key + ": " + std::to_string(i) + " is out of range");
  v = int(i);
}
void read(const Json& j, const char* key, float& v, const std::string& where) {
  if (j.contains(key)) v = float(json_number(j[key], where + "." + key));
}
void read(const Json& j, const char* key, bool& v, const std::string& where) {
  if (j.contains(key)) v = json_bool(j[key], where + "." + key);
}

}  // namespace

Json engine_config_json(const EngineConfig& c) {
  Json policy = {{"state_dim", c.policy.state_dim},
                 {"action_dim", c.policy.action_dim},
                 {"heads", c.policy.heads},
                 {"activation", to_string(c.policy.activation)},
                 {"log_scale_min", json_value(double(c.policy.log_scale_min))},
                 {"log_scale_max", json_value(double(c.policy.log_scale_max))},
                 {"hidden", c.policy.hidden}};
  Json method = {{"name", c.method.name},
                 {"rule", to_string(c.method.rule)},
                 {"controlled", c.method.controlled},
                 {"noise", to_string(c.method.noise)},
                 {"delta_bar", json_value(c.method.delta_bar)},
                 {"sigma_bar", json_value(c.method.sigma_bar)},
                 {"noise_time_constant_s", json_value(c.method.noise_time_constant_s)},
                 {"dagger_beta0", json_value(c.method.dagger_beta0)},
                 {"dagger_decay", json_value(c.method.dagger_decay)},
                 {"gate_norm", to_string(c.method.gate_norm)},
                 {"deployment", to_string(c.method.deployment)}};
  Json opt = {{"kind", to_string(c.optimizer.kind)},
              {"lr", json_value(c.optimizer.lr)},
              {"beta1", json_value(c.optimizer.beta1)},
              {"beta2", json_value(c.optimizer.beta2)},
              {"eps", json_value(c.optimizer.eps)},
              {"k_dof", json_value(c.optimizer.k_dof)},
              {"beta_dof", json_value(c.optimizer.beta_dof)},
              {"bias_correction", to_string(c.optimizer.bias_correction)}};
  Json cons = {{"itp_budget", json_value(c.consensus.itp_budget)},
               {"p_max", json_value(c.consensus.p_max)}};
  return {{"policy", policy},
          {"method", method},
          {"optimizer", opt},
          {"consensus", cons},
          {"control_period_s", json_value(c.control_period_s)},
          {"eps", json_value(c.eps)},
          {"multiplier_lr_scale", json_value(c.multiplier_lr_scale)},
          {"nll_beta", json_value(c.nll_beta)},
          {"epochs_per_episode", c.epochs_per_episode},
          {"batch_size", c.batch_size},
          {"normalization", to_string(c.normalization)},
          {"normalization_std_floor", json_value(c.normalization_std_floor)},
          {"training", c.training == TrainingMode::kBackground ? "background" : "synchronous"},
          // Seeds are 64-bit: as a decimal string so that no reader loses a bit to a double.
          {"seed", std::to_string(c.seed)}};
}

namespace {

// The "method" object: a named method, then any field it overrides.
void read_method(const Json& m, MethodConfig& method) {
  json_object(m, "method");
  if (m.contains("name")) method = MethodConfig::by_name(json_string(m["name"], "method.name"));
  if (m.contains("rule"))
    method.rule = name_from<RuleKind>(json_string(m["rule"], "method.rule"), "method.rule");
  read(m, "controlled", method.controlled, "method");
  if (m.contains("noise"))
    method.noise = name_from<NoiseKind>(json_string(m["noise"], "method.noise"), "method.noise");
  read(m, "delta_bar", method.delta_bar, "method");
  read(m, "sigma_bar", method.sigma_bar, "method");
  read(m, "noise_time_constant_s", method.noise_time_constant_s, "method");
  read(m, "dagger_beta0", method.dagger_beta0, "method");
  read(m, "dagger_decay", method.dagger_decay, "method");
  try {
    if (m.contains("gate_norm"))
      method.gate_norm = gate_norm_from(json_string(m["gate_norm"], "method.gate_norm"));
    if (m.contains("deployment"))
      method.deployment = deployment_from(json_string(m["deployment"], "method.deployment"));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("method: ") + e.what());
  }
}

// The "policy" object: the network's sizes and activation.
void read_policy(const Json& p, PolicyConfig& policy) {
  json_object(p, "policy");
  read(p, "state_dim", policy.state_dim, "policy");
  read(p, "action_dim", policy.action_dim, "policy");
  read(p, "heads", policy.heads, "policy");
  if (p.contains("activation"))
    policy.activation = name_from<Activation>(json_string(p["activation"], "policy.activation"),
                                              "policy.activation");
  read(p, "log_scale_min", policy.log_scale_min, "policy");
  read(p, "log_scale_max", policy.log_scale_max, "policy");
  if (p.contains("hidden")) {
    policy.hidden.clear();
    for (const Json& h : json_array(p["hidden"], "policy.hidden"))
      policy.hidden.push_back(int(json_int(h, "policy.hidden[]")));
  }
}

// The "optimizer" object.
void read_optimizer(const Json& o, OptimizerConfig& optimizer) {
  json_object(o, "optimizer");
  if (o.contains("kind"))
    optimizer.kind =
        name_from<OptimizerKind>(json_string(o["kind"], "optimizer.kind"), "optimizer.kind");
  read(o, "lr", optimizer.lr, "optimizer");
  read(o, "beta1", optimizer.beta1, "optimizer");
  read(o, "beta2", optimizer.beta2, "optimizer");
  read(o, "eps", optimizer.eps, "optimizer");
  read(o, "k_dof", optimizer.k_dof, "optimizer");
  read(o, "beta_dof", optimizer.beta_dof, "optimizer");
  // Sessions written before the bias correction was stored used the paper's step correction.
  optimizer.bias_correction = BiasCorrection::kStep;
  if (o.contains("bias_correction"))
    optimizer.bias_correction =
        name_from<BiasCorrection>(json_string(o["bias_correction"], "optimizer.bias_correction"),
                                  "optimizer.bias_correction");
}

// The "consensus" object.
void read_consensus(const Json& k, ConsensusConfig& consensus) {
  json_object(k, "consensus");
  read(k, "itp_budget", consensus.itp_budget, "consensus");
  read(k, "p_max", consensus.p_max, "consensus");
}

// The top-level numbers and modes beside the four objects.
void read_engine_fields(const Json& j, EngineConfig& c) {
  read(j, "control_period_s", c.control_period_s, "configuration");
  read(j, "eps", c.eps, "configuration");
  read(j, "multiplier_lr_scale", c.multiplier_lr_scale, "configuration");
  read(j, "nll_beta", c.nll_beta, "configuration");
  // Files written before the passes per episode were stored trained once per episode, as
  // EngineConfig{} (the paper) does.
  read(j, "epochs_per_episode", c.epochs_per_episode, "configuration");
  read(j, "batch_size", c.batch_size, "configuration");
  // Sessions written before the choice was recorded used the engine's every-epoch fit (the
  // engine's default then).
  c.normalization = InputNormalization::kEveryEpoch;
  if (j.contains("normalization"))
    c.normalization = name_from<InputNormalization>(
        json_string(j["normalization"], "normalization"), "normalization");
  read(j, "normalization_std_floor", c.normalization_std_floor, "configuration");
  if (j.contains("training")) {
    const std::string& t = json_string(j["training"], "training");
    if (t == "background")
      c.training = TrainingMode::kBackground;
    else if (t == "synchronous")
      c.training = TrainingMode::kSynchronous;
    else
      throw std::runtime_error("training: unknown mode '" + t + "'");
  }
}

// The seed: a decimal string (as written), or a number from older or hand-written files.
std::uint64_t read_seed(const Json& s) {
  if (s.is_string()) {
    const std::string& text = s.get_ref<const std::string&>();
    std::size_t used = 0;
    std::uint64_t seed = 0;
    try {
      seed = std::stoull(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size())
      throw std::runtime_error("seed: expected a decimal integer, found '" + text + "'");
    return seed;
  }
  if (s.is_number_unsigned()) return s.get<std::uint64_t>();
  return std::uint64_t(json_int(s, "seed"));
}

}  // namespace

EngineConfig engine_config_from_json(const Json& j) {
  json_object(j, "engine configuration");
  EngineConfig c;
  if (j.contains("method")) read_method(j["method"], c.method);
  if (j.contains("policy")) read_policy(j["policy"], c.policy);
  if (j.contains("optimizer")) read_optimizer(j["optimizer"], c.optimizer);
  if (j.contains("consensus")) read_consensus(j["consensus"], c.consensus);
  read_engine_fields(j, c);
  if (j.contains("seed")) c.seed = read_seed(j["seed"]);
  return c;
}

EpisodeInfo episode_info(std::int64_t episode, const std::string& task, const EngineConfig& config,
                         const std::string& mode) {
  EpisodeInfo e;
  e.episode = episode;
  e.task = task;
  e.method = mode == "deploy" ? std::string("Agent") : config.method.name;
  e.mode = mode;
  e.params_json = json_dump(engine_config_json(config));
  e.seed = config.seed;
  e.state_dim = config.policy.state_dim;
  e.action_dim = config.policy.action_dim;
  e.heads = config.policy.heads;
  return e;
}

}  // namespace cubedagger::record
