#pragma once
// Export and import in the robomimic HDF5 layout, so that recorded teaching data can be trained on
// with the field's tools:
//
//   data                      attrs: total (samples), env_args (JSON text)
//   data/demo_N               attrs: num_samples, cubedagger_episode, method, mode, outcome, score
//   data/demo_N/obs/state     N x |S| float32   the observation s
//   data/demo_N/next_obs/state N x |S| float32  the observation after the step (obs[t + 1]; the
//                                                last step repeats its own observation)
//   data/demo_N/states        N x 0 float64     placeholder: no MuJoCo state to restore
//   data/demo_N/actions       N x |A| float64   the labels: the expert's action a where the step
//                                                had one, else the executed action a^c
//   data/demo_N/rewards       N float64
//   data/demo_N/dones         N int64           1 on the last step of an episode that ended
//   data/demo_N/executed_actions N x |A| float64 a^c, what ran on the robot
//   data/demo_N/has_expert    N uint8           1 where `actions` is an expert label
//   mask/<mode>               fixed-length byte strings: the demos of each mode (teach, deploy),
//                             robomimic's filter keys
//
// env_args = {"env_name": task, "type": 2, "env_kwargs": {state_dim, action_dim,
// control_period_s, method, cubedagger_params}}; type 2 is robomimic's generic (gym) type.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cubedagger/dataset.hpp"
#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_store.hpp"

namespace cubedagger::record {

struct ExportOptions {
  bool teach_only = false;  ///< leave out deployment (agent-only) episodes
};

struct ExportResult {
  std::int64_t demos = 0;
  std::int64_t samples = 0;
};

/// Write the session's episodes (one demo each, empty episodes left out) to `hdf5_path`
/// atomically (temporary file, then rename): an existing file is replaced only once the new one is
/// complete. Throws SessionError naming the file and the fix (disk full, read-only folder).
ExportResult export_robomimic(const SessionStore& store, const std::string& hdf5_path,
                              const ExportOptions& options = {});

struct Demo {
  std::string name;  ///< "demo_0", ...
  std::int64_t samples = 0;
  std::vector<float> states;    ///< samples x state_dim, row-major
  std::vector<double> actions;  ///< samples x action_dim
  std::vector<double> rewards;  ///< samples (zeros when the file has none)
  std::vector<std::int64_t> dones;
  std::vector<double> executed;          ///< samples x action_dim (= actions when absent)
  std::vector<std::uint8_t> has_expert;  ///< samples (all 1 when absent)
  Json attributes = Json::object();      ///< method, mode, outcome, score, cubedagger_episode
};

struct ImportedDemos {
  std::string path;
  Json env_args = Json::object();
  int state_dim = 0;
  int action_dim = 0;
  std::vector<std::string> obs_keys;  ///< observation datasets concatenated into the state
  std::vector<Demo> demos;            ///< in demo-number order
  std::int64_t samples() const;
  /// The (s, a) pairs labelled by an expert, as a training dataset.
  std::unique_ptr<Dataset> to_dataset() const;
  /// Append them to an existing dataset of the same sizes (an engine's, for training on them).
  void append_to(Dataset& data) const;
};

/// Read a robomimic HDF5 file. Observations: obs/state when present, else every dataset of obs/
/// concatenated in name order (robomimic's low-dimensional keys). Throws SessionError with a
/// message naming the file and what is missing or malformed.
ImportedDemos import_robomimic(const std::string& hdf5_path);

/// Write imported demos as a new session file (one teaching episode per demo, method "imported",
/// no agent candidates). Refuses to overwrite an existing file.
void write_imported_session(const ImportedDemos& demos, const std::string& session_path);

}  // namespace cubedagger::record
