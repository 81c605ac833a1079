#pragma once
// The method and all its parameters as JSON text (the params_json of an episode), and back.

#include <string>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {

/// Every field of the engine's configuration (policy, method, optimiser, consensus, schedule).
Json engine_config_json(const EngineConfig& config);
/// The inverse of engine_config_json(). Missing members keep their defaults (the method's
/// defaults come from MethodConfig::by_name). Throws std::runtime_error naming the bad member.
EngineConfig engine_config_from_json(const Json& json);

/// Episode metadata for an episode run by `config` on `task` ("teach", or "deploy" for the agent
/// alone, whose method is then "Agent").
EpisodeInfo episode_info(std::int64_t episode, const std::string& task, const EngineConfig& config,
                         const std::string& mode = "teach");

}  // namespace cubedagger::record
