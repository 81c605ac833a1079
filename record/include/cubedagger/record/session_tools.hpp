#pragma once
// What can be done with a recorded session: summarise it, replay its consensus from the stored
// candidates, and resume teaching from it.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cubedagger/engine.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {

struct EpisodeSummary {
  EpisodeInfo info;
  std::int64_t steps = 0;
  std::int64_t expert_steps = 0;   ///< steps with an expert action
  std::int64_t dataset_steps = 0;  ///< steps whose (s, a) entered the dataset
  double duration_s = 0;           ///< first to last step (wall clock) plus one control period
  double diff = 0;        ///< mean over expert steps of mean_i |a_i - a^c_i| (paper's Diff)
  double reward_sum = 0;  ///< sum of the recorded rewards (the paper's score)
};

struct SessionSummary {
  std::string path;
  std::string created_by;  ///< software version that created the file
  int schema_version = 0;
  std::vector<EpisodeSummary> episodes;
  std::int64_t total_steps = 0;
  std::int64_t dataset_rows = 0;
  std::int64_t policy_snapshots = 0;
  std::map<std::string, std::int64_t> methods;  ///< episodes per method
};

SessionSummary summarize(const SessionStore& store);
/// A human-readable table of the summary (what `cubedagger inspect` prints).
std::string format_summary(const SessionSummary& summary);

struct ReplayResult {
  std::int64_t episode = 0;
  std::string method;
  std::string rule;  ///< "consensus", "switch", ...
  std::int64_t steps = 0;
  std::int64_t mismatches = 0;  ///< steps whose recomputed a^c differs by more than tolerance
  double max_abs_error = 0;     ///< largest |recomputed - recorded| over steps and dimensions
  std::int64_t first_mismatch_step = -1;
  std::int64_t fault_steps = 0;  ///< steps where the engine ignored a non-finite agent
  bool ok() const { return mismatches == 0; }
};

/// Recompute the executed action of every step of `episode` from its stored candidates, means,
/// scales, noise and expert action, with the method and consensus settings stored in the episode
/// (consensus rules through consensus_step, the others through make_rule; steps without an
/// expert through the agent-only consensus, as the engine runs them), and compare with the
/// recorded a^c. Steps flagged policy_fault are checked against the expert's action when there
/// was one and skipped otherwise. Throws SessionError when the episode is missing or holds no
/// candidates.
ReplayResult replay_episode(const SessionStore& store, std::int64_t episode,
                            double tolerance = 1e-12);

/// The engine configuration of the session's last episode that stored one (for resuming with
/// the same method and parameters). Throws SessionError when the session has none.
EngineConfig session_engine_config(const SessionStore& store);

struct ResumeResult {
  std::int64_t next_episode = 0;  ///< the episode counter given to the engine
  std::int64_t dataset_rows = 0;  ///< rows rebuilt into the engine's dataset
  bool policy_restored = false;
  std::int64_t policy_episodes = 0;  ///< episodes of training behind the restored policy
  std::int64_t interrupted_episodes = 0;
  std::string message;  ///< what was restored, for the log
};

/// Bring an engine back to where the session stopped: its dataset is rebuilt from the stored
/// steps that entered it, the newest policy snapshot (with the optimiser state) is loaded and the
/// episode counter is set past the last stored episode. The engine must have been made with the
/// session's sizes (see session_engine_config()); otherwise SessionError(kMismatch) says which
/// size differs. Then open a Recorder on the same file and go on teaching.
ResumeResult resume_session(const std::string& path, Engine& engine);

/// What resume_session() restores, read from the file without touching an engine, so that a
/// control loop's engine can take it in a moment between two ticks (apply_resume()).
struct ResumeData {
  std::unique_ptr<Dataset> dataset;  ///< the rows that entered the dataset, in order
  std::optional<PolicyFile> policy;  ///< the newest policy snapshot, if any
  ResumeResult result;               ///< the counts and the message (dataset_rows set)
};
/// Reads everything resume_session() restores, checking the episodes' sizes against
/// `state_dim` and `action_dim` (SessionError(kMismatch) naming the difference; kCorrupt for a
/// snapshot that does not decode).
ResumeData read_resume(const std::string& path, int state_dim, int action_dim);

}  // namespace cubedagger::record
