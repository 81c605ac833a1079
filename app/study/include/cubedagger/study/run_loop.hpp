#pragma once
// One learning run on a simulated task with its simulated expert, and the evaluation of a trained
// policy (alone, with and without the paper's disturbance). Used by `cubedagger run` and `eval`.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "cubedagger/engine.hpp"
#include "cubedagger/environment.hpp"
#include "cubedagger/presets.hpp"
#include "cubedagger/sim/disturbance.hpp"

namespace cubedagger::study {

/// The simulated human of HG-DAgger: it takes over at step t when the agent's action of step t-1
/// differed from the expert's by more than `threshold` in some dimension (max norm, normalised
/// action units), i.e. a person reacting one control period late to a visible mistake.
inline constexpr double kDefaultHgThreshold = 0.3;

/// The choices where the implementation could depart from the paper and EnsembleDAgger, each
/// selectable so that its effect can be measured (docs/results.md). The defaults are the paper's
/// (and EnsembleDAgger's where the paper is silent).
/// The engine's default floor of the normalisation's std (EngineConfig::normalization_std_floor).
inline constexpr double kDefaultNormalizationFloor = 1e-3;

struct Departures {
  /// "" = the method's own deployment (the ensemble mean for EV1, EV2, C1 and the baselines, the
  /// consensus for C2, C3 and Agent); "mean" or "consensus" force one for every method.
  std::string deployment;
  /// The switching rule's norms: "ensembledagger" (default) or "max" (GateNorm).
  std::string gate_norm = to_string(GateNorm::kEnsembleDAgger);
  /// Learning rate of the lambda and delta heads relative to the policy's (1 = the paper's).
  double multiplier_lr_scale =
      learning_preset(LearningPreset::kSimulationStudy).multiplier_lr_scale;
  /// How the evaluation's disturbance meets the action.
  sim::DisturbanceMode disturbance = sim::DisturbanceMode::kReplace;
  /// The policy's input normalisation: none (the paper's and the preset's), first-epoch or
  /// every-epoch (departures).
  InputNormalization normalization =
      learning_preset(LearningPreset::kSimulationStudy).normalization;
  /// Smallest std the normalisation divides by (used by first-epoch and every-epoch only).
  double normalization_floor = kDefaultNormalizationFloor;

  /// Apply to an engine configuration (method, loss). Throws std::invalid_argument for unknown
  /// names.
  void apply(EngineConfig& config) const;
  /// Command-line arguments that reproduce the non-default choices (for the sweep's jobs).
  std::vector<std::string> args() const;
  /// Add every choice to the JSON object `j` (run.json, study.json).
  void add_json_members(nlohmann::json& j) const;
  /// true when every choice is the default.
  bool is_default() const { return args().empty(); }
};

struct RunOptions {
  std::string task;
  std::string method;
  std::uint64_t seed = 0;
  int episodes = 20;
  int max_steps = 0;      ///< cap on steps per episode, 0 = the task's own episode length
  int eval_episodes = 5;  ///< evaluation episodes after training, per variant (clean, disturbed)
  double hg_threshold = kDefaultHgThreshold;
  std::string model_path;  ///< MJCF override for the task ("" = default)
  /// Session file that records every step of every training episode ("" = no recording; see
  /// docs/sessions.md). A new recording refuses a file that already holds episodes.
  std::string record_path;
  /// Continue the session in `record_path`: its dataset, newest policy (with the optimiser
  /// state) and episode counter are restored, and the run goes on recording into the same file
  /// until `episodes` episodes exist in all. `task`, `method` and `seed` must be the session's.
  bool resume = false;
  /// Called with recording problems as they are found (steps dropped, disk failing); optional.
  std::function<void(const std::string&)> on_warning;
  Departures departures;
  /// How long a full disk is waited for before the recording, and with it the run, stops.
  double record_give_up_s = 3.0;
  /// Checked at every step: true ends the run (the episode is recorded as interrupted) with
  /// study::Interrupted. Defaults to study::interrupted() (SIGINT, SIGTERM).
  std::function<bool()> should_stop;
};

/// Metrics of one data-collection episode (one row of metrics.csv).
struct EpisodeRow {
  int episode = 0;
  int steps = 0;
  double score = 0;         ///< sum of rewards
  double diff = 0;          ///< mean over steps of mean_i |a_i - a^c_i|
  double expert_share = 0;  ///< mean over steps of the expert's share of a^c
  double collect_s = 0;     ///< wall time of the steps (environment + expert + engine)
  double train_s = 0;       ///< wall time of the epoch at the episode's end
  double wall_s = 0;        ///< collect_s + train_s
  double steps_per_s = 0;   ///< environment steps per second while collecting
  std::int64_t dataset_rows = 0;
  /// Mean over steps of mean_i |a^pi_i - a_i|: the agent's own proposal (the mean of its
  /// candidates) against the expert's label, whoever acted. For BC (the expert acts throughout)
  /// it is the fit error of the policy trained so far on the expert's states of an episode it
  /// has not been trained on.
  double agent_diff = 0;
};

/// One evaluation episode (one row of eval.csv).
struct EvalRow {
  int episode = 0;
  bool disturbed = false;
  std::uint64_t env_seed = 0;
  int steps = 0;
  double score = 0;
  int disturbed_entries = 0;  ///< action entries the disturbance replaced
  /// The policy acting alone with the expert labelling the states it visits: mean over steps of
  /// mean_i |a_i - a^expert_i| (the policy's action before the disturbance). NaN when no expert
  /// labels (the expert and zero baselines).
  double expert_diff = std::numeric_limits<double>::quiet_NaN();
  /// How smoothly the actor acts: mean over steps t >= 1 of mean_i |a_i(t) - a_i(t-1)| of its
  /// own actions (before the disturbance).
  double action_change = 0;
};

/// Who acts during an evaluation.
enum class Actor { kPolicy, kExpert, kZero };

/// The column names of metrics.csv and eval.csv.
std::vector<std::string> metrics_header();
std::vector<std::string> eval_header();
std::vector<std::string> to_cells(const EpisodeRow& r);
std::vector<std::string> to_cells(const EvalRow& r);

/// Environment seed of training episode `episode` of run seed `seed`; evaluation seeds come from a
/// separate stream so that no evaluation episode starts from a training episode's initial state.
std::uint64_t training_env_seed(std::uint64_t seed, int episode);
std::uint64_t evaluation_env_seed(std::uint64_t seed, int episode, bool disturbed);

/// Everything a learning run produces.
struct RunResult {
  std::vector<EpisodeRow> episodes;
  std::vector<EvalRow> evaluation;
  PolicyFile policy;
  int observation_dim = 0, action_dim = 0;
  double total_wall_s = 0;
  int first_episode = 0;       ///< index of the first training episode run (> 0 after a resume)
  std::string resume_message;  ///< what a resume restored ("" without --resume)
  std::string record_summary;  ///< what was recorded where ("" without recording)
  /// Non-empty when the recording is incomplete (steps dropped or rejected, writes that failed):
  /// the recorder's message and counts. The run's own results are still valid.
  std::string record_problem;
};

/// What a session file says about the run that recorded it (for `cubedagger run --resume`).
struct RecordedRun {
  std::string task;    ///< task of the last teaching episode that stored its parameters
  std::string method;  ///< its method
  std::uint64_t seed = 0;
  std::int64_t next_episode = 0;  ///< episodes stored so far (the next episode's index)
  /// The input normalisation the session's engine was configured with (a session written before
  /// it was recorded: every-epoch, the engine's default then).
  InputNormalization normalization = InputNormalization::kEveryEpoch;
  double normalization_floor = kDefaultNormalizationFloor;
  /// The switching rule's norms, the multiplier's learning-rate scale and the deployment the
  /// session's engine was configured with (deployment "" when it is the method's own).
  std::string gate_norm = to_string(GateNorm::kEnsembleDAgger);
  double multiplier_lr_scale = LossConfig::kPaperMultiplierLrScale;
  std::string deployment;
};

/// Read the task, method, seed and input normalisation of a recorded session. Throws
/// record::SessionError when the file cannot be read or holds no teaching episode with parameters.
RecordedRun read_recorded_run(const std::string& session_path);

/// Check a task and method name before doing any work (std::invalid_argument naming the known
/// ones).
void validate_task(const std::string& task);
void validate_method(const std::string& method);

/// The engine configuration of a simulated run.
EngineConfig simulation_engine_config(const Environment& env, const std::string& method,
                                      std::uint64_t seed, const Departures& departures = {});

/// Run the learning loop and then the evaluation. `on_episode` is called after every training
/// episode (progress display); `on_eval` after every evaluation episode.
RunResult run_learning(const RunOptions& options,
                       const std::function<void(const EpisodeRow&)>& on_episode = {},
                       const std::function<void(const EvalRow&)>& on_eval = {});

/// Evaluate an actor on `env`: `episodes` clean episodes then `episodes` disturbed ones (each
/// variant only if requested). `engine` is needed for Actor::kPolicy (deploy_step) and `expert`
/// for Actor::kExpert; with Actor::kPolicy an `expert` labels the visited states (expert_diff)
/// and does not act.
std::vector<EvalRow> evaluate(Environment& env, Actor actor, Engine* engine, Expert* expert,
                              std::uint64_t seed, int episodes, int max_steps, bool clean,
                              bool disturbed,
                              const std::function<void(const EvalRow&)>& on_eval = {},
                              sim::DisturbanceMode disturbance = sim::DisturbanceMode::kReplace);

/// An engine that deploys a saved policy on `env`; refuses a policy whose state or action size
/// does not match the task, naming both.
/// `departures` may force the deployment.
std::unique_ptr<Engine> engine_for_policy(const PolicyFile& file, const Environment& env,
                                          const std::string& origin,
                                          const Departures& departures = {});

/// Write a run's results into `out` atomically: everything goes into a temporary sibling folder,
/// the "DONE" marker is written last, and the folder is renamed to `out`. An existing `out` is
/// refused unless `overwrite`.
void write_run_dir(const std::filesystem::path& out, const RunOptions& options,
                   const RunResult& result, bool overwrite);

/// True when `dir` holds a finished run (its DONE marker exists).
bool run_is_done(const std::filesystem::path& dir);
inline constexpr const char* kDoneMarker = "DONE";

}  // namespace cubedagger::study
