#include "cubedagger/record/session_tools.hpp"

#include <cmath>
#include <cstdio>
#include <memory>

#include "cubedagger/consensus.hpp"
#include "cubedagger/record/session_config.hpp"
#include "cubedagger/rules.hpp"
#include "cubedagger/serialization.hpp"

namespace cubedagger::record {

SessionSummary summarize(const SessionStore& store) {
  SessionSummary s;
  s.path = store.path();
  s.created_by = store.meta("software_version");
  s.schema_version = std::atoi(store.meta("schema_version").c_str());
  s.policy_snapshots = store.policy_count();
  for (const EpisodeInfo& info : store.episodes()) {
    EpisodeSummary e;
    e.info = info;
    std::int64_t first_ns = 0, last_ns = 0;
    double first_t = 0, last_t = 0;
    store.for_each_step(info.episode, [&](const StepRow& row) {
      const StepRecord& r = row.record;
      if (e.steps == 0) {
        first_ns = row.wall_time_ns;
        first_t = r.time_s;
      }
      last_ns = row.wall_time_ns;
      last_t = r.time_s;
      ++e.steps;
      e.reward_sum += row.reward;
      if (row.in_dataset) ++e.dataset_steps;
      if (r.has_expert && r.executed.size() > 0) {
        ++e.expert_steps;
        e.diff += (r.expert_action - r.executed).cwiseAbs().mean();
      }
    });
    if (e.expert_steps > 0) e.diff /= double(e.expert_steps);
    if (e.steps > 0) {
      // One control period past the last step: the steps' own clock gives the period.
      const double period = e.steps > 1 ? (last_t - first_t) / double(e.steps - 1) : 0.0;
      e.duration_s = double(last_ns - first_ns) * 1e-9 + period;
    }
    s.total_steps += e.steps;
    s.dataset_rows += e.dataset_steps;
    ++s.methods[info.method.empty() ? std::string("?") : info.method];
    s.episodes.push_back(std::move(e));
  }
  return s;
}

std::string format_summary(const SessionSummary& s) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "session %s (format %d, created by %s)\n", s.path.c_str(),
                s.schema_version, s.created_by.empty() ? "?" : s.created_by.c_str());
  out += line;
  double total_s = 0;
  for (const auto& e : s.episodes) total_s += e.duration_s;
  std::snprintf(line, sizeof line,
                "%zu episodes, %lld steps, %.1f s recorded, %lld dataset rows, %lld policy "
                "snapshots\n",
                s.episodes.size(), static_cast<long long>(s.total_steps), total_s,
                static_cast<long long>(s.dataset_rows), static_cast<long long>(s.policy_snapshots));
  out += line;
  out += "methods:";
  for (const auto& [m, n] : s.methods) {
    std::snprintf(line, sizeof line, " %s (%lld)", m.c_str(), static_cast<long long>(n));
    out += line;
  }
  out += "\n\n";
  std::snprintf(line, sizeof line, "%7s  %-12s %-10s %-7s %7s %7s %9s %10s %11s  %s\n", "episode",
                "task", "method", "mode", "steps", "expert", "time[s]", "Diff", "score", "outcome");
  out += line;
  for (const auto& e : s.episodes) {
    std::snprintf(
        line, sizeof line, "%7lld  %-12s %-10s %-7s %7lld %7lld %9.2f %10.5f %11.4f  %s\n",
        static_cast<long long>(e.info.episode), e.info.task.c_str(), e.info.method.c_str(),
        e.info.mode.c_str(), static_cast<long long>(e.steps),
        static_cast<long long>(e.expert_steps), e.duration_s, e.diff, e.reward_sum,
        e.info.ended ? (e.info.outcome.empty() ? "ended" : e.info.outcome.c_str()) : "running");
    out += line;
  }
  return out;
}

namespace {

EngineConfig config_of(const SessionStore& store, const EpisodeInfo& info) {
  if (!info.params_json.empty() && info.params_json != "{}") {
    try {
      return engine_config_from_json(
          json_parse(info.params_json, "parameters of episode " + std::to_string(info.episode)));
    } catch (const SessionError&) {
      throw;
    } catch (const std::exception& e) {
      throw SessionError(SessionErrorKind::kCorrupt, "session file '" + store.path() +
                                                         "': " + e.what() +
                                                         ". The stored parameters are damaged.");
    }
  }
  EngineConfig c;
  if (!info.method.empty() && info.method != "Agent" && info.method != "imported")
    c.method = MethodConfig::by_name(info.method);
  return c;
}

}  // namespace

ReplayResult replay_episode(const SessionStore& store, std::int64_t episode, double tolerance) {
  auto info = store.episode(episode);
  if (!info)
    throw SessionError(SessionErrorKind::kMismatch,
                       "session file '" + store.path() + "' has no episode " +
                           std::to_string(episode) + ". Run 'cubedagger inspect " + store.path() +
                           "' to list its episodes.");
  if (info->heads <= 0)
    throw SessionError(SessionErrorKind::kMismatch,
                       "episode " + std::to_string(episode) + " of '" + store.path() +
                           "' holds no agent candidates (it was imported); there is no "
                           "consensus to replay.");
  EngineConfig config = config_of(store, *info);
  MethodConfig method = config.method;
  if (info->mode == "deploy") {
    // Deployment runs the agent alone (Engine::deploy_step).
    method.rule = RuleKind::kAgentOnly;
  }
  // Without an expert the engine deploys the agent the method's way: the ensemble mean or the
  // agent-only consensus (MethodConfig::deployment), with the session's sigma_bar.
  MethodConfig alone = MethodConfig::by_name("Agent");
  alone.sigma_bar = method.sigma_bar;
  alone.deployment = method.deployment;
  const std::unique_ptr<ActionRule> alone_rule = make_rule(alone, config.consensus);
  ReplayResult res;
  res.episode = episode;
  res.method = info->method;
  res.rule = to_string(method.rule);
  std::unique_ptr<ActionRule> rule;
  const bool deploy = method.rule == RuleKind::kAgentOnly;
  if (method.rule != RuleKind::kConsensus && !deploy) rule = make_rule(method, config.consensus);
  StepRecord work;
  Vec weights, rho, p, executed;
  store.for_each_step(episode, [&](const StepRow& row) {
    const StepRecord& r = row.record;
    const Vec* recomputed = nullptr;
    if (r.policy_fault) {
      // The engine ignored a non-finite agent: the expert ran, or the previous action was held
      // (which the record of this step alone cannot tell).
      ++res.fault_steps;
      if (!r.has_expert) return;
      recomputed = &r.expert_action;
    } else if (!r.has_expert || deploy) {
      work = r;
      work.has_expert = false;
      alone_rule->decide(work);
      recomputed = &work.executed;
    } else if (method.rule == RuleKind::kConsensus) {
      consensus_step(r.candidates, r.means, r.scales, r.expert_action.data(), method.sigma_bar,
                     config.consensus, weights, rho, p, executed);
      recomputed = &executed;
    } else {
      work = r;
      rule->decide(work);
      recomputed = &work.executed;
    }
    double err = 0;
    if (recomputed->size() != r.executed.size()) {
      err = HUGE_VAL;
    } else {
      for (Eigen::Index i = 0; i < r.executed.size(); ++i) {
        double d = std::fabs((*recomputed)[i] - r.executed[i]);
        if (!(d <= err)) err = d;  // NaN counts as a mismatch
      }
    }
    res.max_abs_error = std::max(res.max_abs_error, err);
    if (!(err <= tolerance)) {
      ++res.mismatches;
      if (res.first_mismatch_step < 0) res.first_mismatch_step = r.step;
    }
    ++res.steps;
  });
  return res;
}

EngineConfig session_engine_config(const SessionStore& store) {
  auto eps = store.episodes();
  for (auto it = eps.rbegin(); it != eps.rend(); ++it)
    if (it->mode == "teach" && !it->params_json.empty() && it->params_json != "{}")
      return config_of(store, *it);
  throw SessionError(SessionErrorKind::kMismatch,
                     "session file '" + store.path() +
                         "' stores no engine configuration (no teaching episode with parameters); "
                         "start a new session instead.");
}

ResumeData read_resume(const std::string& path, int state_dim, int action_dim) {
  SessionStore store(path, OpenMode::kReadOnly);
  ResumeData data;
  ResumeResult& res = data.result;
  const auto episodes = store.episodes();
  for (const EpisodeInfo& e : episodes) {
    if (e.state_dim != state_dim || e.action_dim != action_dim)
      throw SessionError(SessionErrorKind::kMismatch,
                         "cannot resume '" + path + "': episode " + std::to_string(e.episode) +
                             " has " + std::to_string(e.state_dim) + " state and " +
                             std::to_string(e.action_dim) + " action dimensions, the engine has " +
                             std::to_string(state_dim) + " and " + std::to_string(action_dim) +
                             ". Resume with the session's task and configuration.");
    if (!e.ended || e.outcome == "interrupted") ++res.interrupted_episodes;
  }
  data.dataset = std::make_unique<Dataset>(state_dim, action_dim);
  Dataset& rows = *data.dataset;
  for (const EpisodeInfo& e : episodes)
    store.for_each_step(e.episode, [&](const StepRow& row) {
      if (row.in_dataset) rows.append(row.record.state.data(), row.record.expert_action.data());
    });
  res.dataset_rows = rows.size();
  if (auto snap = store.latest_policy()) {
    try {
      data.policy =
          decode_policy(snap->bytes, path + " (policy snapshot " + std::to_string(snap->id) + ")");
    } catch (const std::exception& e) {
      throw SessionError(SessionErrorKind::kCorrupt,
                         std::string(e.what()) +
                             " The session's data is intact; resume is not "
                             "possible with this snapshot.");
    }
    res.policy_restored = true;
    res.policy_episodes = snap->episodes;
  }
  res.next_episode = store.next_episode();
  res.message =
      "resumed '" + path + "': " + std::to_string(episodes.size()) + " episodes (" +
      std::to_string(res.interrupted_episodes) + " interrupted), " +
      std::to_string(res.dataset_rows) + " dataset rows, " +
      (res.policy_restored
           ? "policy and optimiser state after " + std::to_string(res.policy_episodes) + " episodes"
           : std::string("no policy snapshot (the untrained policy goes on)")) +
      "; next episode " + std::to_string(res.next_episode) + ".";
  return data;
}

ResumeResult resume_session(const std::string& path, Engine& engine) {
  ResumeData data = read_resume(path, engine.state_dim(), engine.action_dim());
  if (data.policy) {
    try {
      engine.load_policy(*data.policy);
    } catch (const std::exception& e) {
      throw SessionError(SessionErrorKind::kMismatch, "cannot resume '" + path + "': " + e.what());
    }
  }
  engine.wait_for_training();
  engine.replace_dataset(*data.dataset);
  engine.set_episode(data.result.next_episode);
  return data.result;
}

}  // namespace cubedagger::record
