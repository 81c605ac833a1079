#pragma once
// Each finished episode's result (its score, the expert's share of a^c, |a - a^c|, its steps)
// kept in the session file's meta table, one value per episode, written in order with the steps
// as the episode ends (so that a crash loses no result already recorded), and read back when a
// session is resumed or opened, for the panel of the agent-alone evaluations. Files recorded
// before results were stored give each ended episode's score and kind from its episode row.

#include <cstdint>
#include <string>
#include <vector>

#include "cubedagger/record/session_store.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/evaluations_view.hpp"

namespace cubedagger::studio {

/// The meta key of a recorded episode's result, e.g. "episode_result/7".
inline std::string episode_result_key(std::int64_t episode) {
  return "episode_result/" + std::to_string(episode);
}

/// The stored value: JSON {"evaluation": false, "steps": 1800, "score": 3, "expert_share": 0.62,
/// "diff": 0.11, "stopped": false, "terminated": false} (non-finite numbers as "nan").
std::string episode_result_json(const session::EpisodeSummary& result);
/// Reads a stored value back (the result's `episode` is left to the caller). Throws
/// std::runtime_error naming `key` and what is wrong with the value.
session::EpisodeSummary parse_episode_result(const std::string& value, const std::string& key);

struct StoredResults {
  /// In the file's order; `episode` is the file's index. Results from an episode row alone
  /// (older files, a malformed value) have a NaN expert's share and |a - a^c|.
  std::vector<session::EpisodeSummary> episodes;
  std::int64_t from_rows = 0;  ///< of which from the episode row alone (no stored result)
  /// One line per stored value that could not be read: the key, the problem and what is shown.
  std::vector<std::string> problems;
};
/// Every ended episode's result (episodes that never ended, aborted or interrupted, have none).
/// A malformed value does not throw: it is named in `problems` and its episode row is used.
StoredResults read_stored_results(const record::SessionStore& store);
/// The same from a file (opened read-only; throws record::SessionError when it cannot be).
StoredResults read_stored_results(const std::string& path);

/// The file's results for the panel, with a note on results from episode rows alone and the
/// problems as one message. Never throws: a file whose results cannot be read at all gives no
/// results and says why (the session itself opens or resumes regardless).
ui::EarlierResults earlier_results_of(const std::string& path);

}  // namespace cubedagger::studio
