#include "cubedagger/record/session_config.hpp"

#include <stdexcept>

#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {
namespace {

// Names written into session files. They are part of the file format: never rename one.
const char* rule_name(RuleKind k) {
  switch (k) {
    case RuleKind::kSwitch:
      return "switch";
    case RuleKind::kConsensus:
      return "consensus";
    case RuleKind::kExpertOnly:
      return "expert_only";
    case RuleKind::kMixture:
      return "mixture";
    case RuleKind::kGated:
      return "gated";
    case RuleKind::kAgentOnly:
      return "agent_only";
  }
  return "consensus";
}
RuleKind rule_from(const std::string& s) {
  for (RuleKind k : {RuleKind::kSwitch, RuleKind::kConsensus, RuleKind::kExpertOnly,
                     RuleKind::kMixture, RuleKind::kGated, RuleKind::kAgentOnly})
    if (s == rule_name(k)) return k;
  throw std::runtime_error("method.rule: unknown rule '" + s + "'");
}
const char* noise_name(NoiseKind k) {
  switch (k) {
    case NoiseKind::kNone:
      return "none";
    case NoiseKind::kWhite:
      return "white";
    case NoiseKind::kRed:
      return "red";
  }
  return "none";
}
NoiseKind noise_from(const std::string& s) {
  for (NoiseKind k : {NoiseKind::kNone, NoiseKind::kWhite, NoiseKind::kRed})
    if (s == noise_name(k)) return k;
  throw std::runtime_error("method.noise: unknown noise '" + s + "'");
}
const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kRelu:
      return "relu";
    case Activation::kTanh:
      return "tanh";
    case Activation::kElu:
      return "elu";
    case Activation::kSilu:
      return "silu";
  }
  return "relu";
}
Activation activation_from(const std::string& s) {
  for (Activation a : {Activation::kRelu, Activation::kTanh, Activation::kElu, Activation::kSilu})
    if (s == activation_name(a)) return a;
  throw std::runtime_error("policy.activation: unknown activation '" + s + "'");
}

void read(const Json& j, const char* key, double& v, const std::string& where) {
  if (j.has(key)) v = j[key].as_number(where + "." + key);
}
void read(const Json& j, const char* key, int& v, const std::string& where) {
  if (j.has(key)) v = int(j[key].as_int(where + "." + key));
}
void read(const Json& j, const char* key, float& v, const std::string& where) {
  if (j.has(key)) v = float(j[key].as_number(where + "." + key));
}
void read(const Json& j, const char* key, bool& v, const std::string& where) {
  if (j.has(key)) v = j[key].as_bool(where + "." + key);
}

}  // namespace

Json engine_config_json(const EngineConfig& c) {
  Json policy = Json::object();
  policy.set("state_dim", c.policy.state_dim)
      .set("action_dim", c.policy.action_dim)
      .set("heads", c.policy.heads)
      .set("activation", activation_name(c.policy.activation))
      .set("log_scale_min", double(c.policy.log_scale_min))
      .set("log_scale_max", double(c.policy.log_scale_max));
  Json hidden = Json::array();
  for (int h : c.policy.hidden) hidden.push(h);
  policy.set("hidden", hidden);

  Json method = Json::object();
  method.set("name", c.method.name)
      .set("rule", rule_name(c.method.rule))
      .set("controlled", c.method.controlled)
      .set("noise", noise_name(c.method.noise))
      .set("delta_bar", c.method.delta_bar)
      .set("sigma_bar", c.method.sigma_bar)
      .set("noise_time_constant_s", c.method.noise_time_constant_s)
      .set("dagger_beta0", c.method.dagger_beta0)
      .set("dagger_decay", c.method.dagger_decay)
      .set("gate_norm", to_string(c.method.gate_norm))
      .set("deployment", to_string(c.method.deployment));

  Json opt = Json::object();
  opt.set("kind", c.optimizer.kind == OptimizerKind::kAdam ? "adam" : "adaterm")
      .set("lr", c.optimizer.lr)
      .set("beta1", c.optimizer.beta1)
      .set("beta2", c.optimizer.beta2)
      .set("eps", c.optimizer.eps)
      .set("k_dof", c.optimizer.k_dof)
      .set("beta_dof", c.optimizer.beta_dof);

  Json cons = Json::object();
  cons.set("itp_budget", c.consensus.itp_budget).set("p_max", c.consensus.p_max);

  Json j = Json::object();
  j.set("policy", policy)
      .set("method", method)
      .set("optimizer", opt)
      .set("consensus", cons)
      .set("control_period_s", c.control_period_s)
      .set("eps", c.eps)
      .set("multiplier_lr_scale", c.multiplier_lr_scale)
      .set("batch_size", c.batch_size)
      .set("training", c.training == TrainingMode::kBackground ? "background" : "synchronous")
      // Seeds are 64-bit: as a decimal string so that no bit is lost to a double.
      .set("seed", std::to_string(c.seed));
  return j;
}

EngineConfig engine_config_from_json(const Json& j) {
  j.as_object("engine configuration");
  EngineConfig c;
  if (j.has("method")) {
    const Json& m = j["method"];
    m.as_object("method");
    if (m.has("name")) c.method = MethodConfig::by_name(m["name"].as_string("method.name"));
    if (m.has("rule")) c.method.rule = rule_from(m["rule"].as_string("method.rule"));
    read(m, "controlled", c.method.controlled, "method");
    if (m.has("noise")) c.method.noise = noise_from(m["noise"].as_string("method.noise"));
    read(m, "delta_bar", c.method.delta_bar, "method");
    read(m, "sigma_bar", c.method.sigma_bar, "method");
    read(m, "noise_time_constant_s", c.method.noise_time_constant_s, "method");
    read(m, "dagger_beta0", c.method.dagger_beta0, "method");
    read(m, "dagger_decay", c.method.dagger_decay, "method");
    try {
      if (m.has("gate_norm"))
        c.method.gate_norm = gate_norm_from(m["gate_norm"].as_string("method.gate_norm"));
      if (m.has("deployment"))
        c.method.deployment = deployment_from(m["deployment"].as_string("method.deployment"));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("method: ") + e.what());
    }
  }
  if (j.has("policy")) {
    const Json& p = j["policy"];
    p.as_object("policy");
    read(p, "state_dim", c.policy.state_dim, "policy");
    read(p, "action_dim", c.policy.action_dim, "policy");
    read(p, "heads", c.policy.heads, "policy");
    if (p.has("activation"))
      c.policy.activation = activation_from(p["activation"].as_string("policy.activation"));
    read(p, "log_scale_min", c.policy.log_scale_min, "policy");
    read(p, "log_scale_max", c.policy.log_scale_max, "policy");
    if (p.has("hidden")) {
      c.policy.hidden.clear();
      for (const Json& h : p["hidden"].as_array("policy.hidden"))
        c.policy.hidden.push_back(int(h.as_int("policy.hidden[]")));
    }
  }
  if (j.has("optimizer")) {
    const Json& o = j["optimizer"];
    o.as_object("optimizer");
    if (o.has("kind")) {
      const std::string& k = o["kind"].as_string("optimizer.kind");
      if (k == "adam")
        c.optimizer.kind = OptimizerKind::kAdam;
      else if (k == "adaterm")
        c.optimizer.kind = OptimizerKind::kAdaTerm;
      else
        throw std::runtime_error("optimizer.kind: unknown optimiser '" + k + "'");
    }
    read(o, "lr", c.optimizer.lr, "optimizer");
    read(o, "beta1", c.optimizer.beta1, "optimizer");
    read(o, "beta2", c.optimizer.beta2, "optimizer");
    read(o, "eps", c.optimizer.eps, "optimizer");
    read(o, "k_dof", c.optimizer.k_dof, "optimizer");
    read(o, "beta_dof", c.optimizer.beta_dof, "optimizer");
  }
  if (j.has("consensus")) {
    const Json& k = j["consensus"];
    k.as_object("consensus");
    read(k, "itp_budget", c.consensus.itp_budget, "consensus");
    read(k, "p_max", c.consensus.p_max, "consensus");
  }
  read(j, "control_period_s", c.control_period_s, "configuration");
  read(j, "eps", c.eps, "configuration");
  read(j, "multiplier_lr_scale", c.multiplier_lr_scale, "configuration");
  read(j, "batch_size", c.batch_size, "configuration");
  if (j.has("training")) {
    const std::string& t = j["training"].as_string("training");
    if (t == "background")
      c.training = TrainingMode::kBackground;
    else if (t == "synchronous")
      c.training = TrainingMode::kSynchronous;
    else
      throw std::runtime_error("training: unknown mode '" + t + "'");
  }
  if (j.has("seed")) {
    const Json& s = j["seed"];
    if (s.type() == Json::Type::kString)
      c.seed = std::stoull(s.as_string("seed"));
    else
      c.seed = std::uint64_t(s.as_int("seed"));
  }
  return c;
}

EpisodeInfo episode_info(std::int64_t episode, const std::string& task, const EngineConfig& config,
                         const std::string& mode) {
  EpisodeInfo e;
  e.episode = episode;
  e.task = task;
  e.method = mode == "deploy" ? std::string("Agent") : config.method.name;
  e.mode = mode;
  e.params_json = engine_config_json(config).dump();
  e.seed = config.seed;
  e.state_dim = config.policy.state_dim;
  e.action_dim = config.policy.action_dim;
  e.heads = config.policy.heads;
  return e;
}

}  // namespace cubedagger::record
