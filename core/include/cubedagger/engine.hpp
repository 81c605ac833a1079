#pragma once
// The learning engine of one teaching session: acts on states at the control rate, aggregates the
// dataset and trains the ensemble at the end of every episode, beside the control loop.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cubedagger/consensus.hpp"
#include "cubedagger/dataset.hpp"
#include "cubedagger/noise.hpp"
#include "cubedagger/optimizer.hpp"
#include "cubedagger/policy.hpp"
#include "cubedagger/rules.hpp"
#include "cubedagger/serialization.hpp"
#include "cubedagger/trainer.hpp"

namespace cubedagger {

enum class TrainingMode : std::uint8_t {
  kSynchronous = 0,  ///< end_episode() trains the epoch before returning (bit-reproducible runs)
  kBackground = 1,   ///< end_episode() hands the epoch to the training thread and returns at once;
                     ///< the new policy is swapped in between two steps when the epoch finishes
};

/// How the policy's input normalisation (per-dimension mean and inverse std of the states) is set.
/// The paper does not normalise its inputs; the normalisation is this project's addition.
enum class InputNormalization : std::uint8_t {
  kEveryEpoch = 0,  ///< re-fitted to the whole dataset before every epoch: the acting policy's
                    ///< function changes at each episode even where its weights did not move
  kFirstEpoch = 1,  ///< fitted once, to the dataset of the first epoch, then kept
  kNone = 2,        ///< identity (mean 0, inverse std 1): the paper's setting
};
const char* to_string(InputNormalization n);
/// "every-epoch", "first-epoch", "none"; throws std::invalid_argument naming the known values.
InputNormalization input_normalization_from_string(const std::string& name);

struct EngineConfig {
  PolicyConfig policy;
  MethodConfig method = MethodConfig::by_name("C3");
  OptimizerConfig optimizer = OptimizerConfig::adaterm();
  ConsensusConfig consensus;
  double control_period_s = 0.05;  ///< dt of the red noise
  double eps = 1e-3;               ///< epsilon of the controlled-uncertainty constraint
  /// Learning rate of the lambda and delta heads relative to the policy's (LossConfig).
  double multiplier_lr_scale = LossConfig::kPaperMultiplierLrScale;
  /// beta of the beta-NLL (LossConfig::nll_beta; 0: the paper's plain NLL).
  double nll_beta = 0;
  int batch_size = 50;
  /// Passes over the whole dataset at the end of every episode (the paper: 1).
  int epochs_per_episode = 1;
  /// The paper's (none); the front ends take theirs from a preset (cubedagger/presets.hpp).
  InputNormalization normalization = InputNormalization::kNone;
  /// Smallest std the normalisation divides by (a near-constant input is not blown up).
  double normalization_std_floor = 1e-3;
  TrainingMode training = TrainingMode::kSynchronous;
  std::uint64_t seed = 0;
};

/// Progress of the epoch in training, readable from any thread.
struct TrainingProgress {
  bool running = false;
  std::int64_t epoch = 0;         ///< epochs finished so far
  std::int64_t batches_done = 0;  ///< of the epoch in progress (or the last one)
  std::int64_t batches_total = 0;
  double last_loss = 0;             ///< mean total loss of the last finished epoch
  double last_epoch_s = 0;          ///< wall time of the last finished epoch
  std::int64_t policy_version = 0;  ///< increments each time a trained policy is published
  std::int64_t rows = 0;            ///< dataset rows the last epoch covered
  /// Non-empty when the last epoch failed (e.g. a non-finite loss): what happened and what to do.
  /// The previous policy is kept acting.
  std::string error;
};

/// Running sums of one episode, for the per-episode metrics.
struct EpisodeMetrics {
  std::int64_t steps = 0;
  double diff_sum = 0;          ///< sum over steps of mean_i |a_i - a^c_i|
  Vec diff_axis_sum;            ///< per action dimension i: sum over steps of |a_i - a^c_i|
  double expert_share_sum = 0;  ///< sum over steps of the expert's share of a^c
  double diff() const { return steps ? diff_sum / double(steps) : 0.0; }
  /// Mean |a_i - a^c_i| over the episode's steps (0 before any step).
  double diff_axis(int i) const { return steps ? diff_axis_sum[i] / double(steps) : 0.0; }
  double expert_share() const { return steps ? expert_share_sum / double(steps) : 0.0; }
};

class Engine {
 public:
  explicit Engine(const EngineConfig& config);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  const EngineConfig& config() const { return config_; }
  int heads() const { return config_.policy.heads; }
  int action_dim() const { return config_.policy.action_dim; }
  int state_dim() const { return config_.policy.state_dim; }

  /// Start an episode: restarts the noise, sets DAgger's beta, resets the episode metrics.
  void begin_episode();

  /// One control step. `expert` (|A| doubles) may be null when no expert is present (the agent
  /// then acts alone by its consensus). `gate` is HG-DAgger's takeover signal. When `record` is
  /// true and an expert is present, (s, a) is appended to the dataset. Allocation-free.
  const StepRecord& step(const float* state, const double* expert, bool gate = false,
                         bool record = true);

  /// Agent-only deployment step (consensus over the K agent candidates, no exploration noise).
  const StepRecord& deploy_step(const float* state);

  /// End the episode and train one epoch on the whole dataset (see TrainingMode).
  void end_episode();

  /// Block until no epoch is in training (background mode); returns at once otherwise.
  void wait_for_training();

  /// True when no epoch is training nor waiting to (always in synchronous mode). Never blocks:
  /// false when the training thread holds its lock at this instant (ask again later). Only the
  /// thread that calls end_episode() starts epochs, so on that thread an idle engine stays idle
  /// until it calls end_episode() again.
  bool training_idle() const;

  TrainingProgress training_progress() const;
  const EpisodeMetrics& episode_metrics() const { return metrics_; }
  std::int64_t episode() const { return episode_; }
  const Dataset& dataset() const { return dataset_; }
  /// For appending only (rows never move, so appends are safe while an epoch reads them); a
  /// change of the rows already there goes through replace_dataset().
  Dataset& dataset() { return dataset_; }
  /// Take `rows` (same sizes) as the dataset, in O(1) (the blocks are swapped; `rows` receives
  /// the old ones). Refused with std::runtime_error while an epoch trains or waits to (the
  /// training thread reads the rows: removing them under it would end the program), so that a
  /// caller queues it until training_idle(), never waits.
  void replace_dataset(Dataset& rows);

  /// The acting policy (a copy: safe to keep).
  EnsemblePolicy policy() const;
  /// Save the acting policy with its optimiser state; load one (refused when its sizes differ
  /// from this engine's configuration, with a clear message).
  PolicyFile policy_file() const;
  /// Waits for the epoch in training first (for programs without a control loop).
  void load_policy(const PolicyFile& file);

  /// A policy file made ready to act and to train on (its copies made), by prepare_policy() on
  /// any thread, installed by install_policy() between two steps.
  struct PreparedPolicy {
    EnsemblePolicy training;
    std::shared_ptr<const EnsemblePolicy> acting;
    std::vector<double> optimizer_state;  ///< empty: keep the optimiser's
    std::int64_t episodes = 0;
  };
  /// Checks the network's sizes against this engine's (std::runtime_error naming both) and
  /// makes the copies. Safe on any thread: it reads only the configuration.
  PreparedPolicy prepare_policy(PolicyFile file) const;
  /// Installs a prepared policy without waiting: a few moves and the optimiser state's copy.
  /// Refused with std::runtime_error while an epoch trains or waits to (see replace_dataset()).
  void install_policy(PreparedPolicy&& prepared);
  /// Restore the episode counter (session resume).
  void set_episode(std::int64_t episode) { episode_ = episode; }

 private:
  void train_epoch(std::int64_t rows);
  void training_thread_main();
  void publish(const EnsemblePolicy& trained, std::vector<double> optimizer_state);
  void finish_step(StepRecord& rec, const float* state, std::int64_t t0_ns);
  void pick_up_new_policy();
  void evaluate_policy(const float* state, bool with_noise);

  EngineConfig config_;
  Dataset dataset_;
  std::unique_ptr<ActionRule> rule_;
  std::unique_ptr<ActionRule> deploy_rule_;
  ColoredNoise noise_;
  StepRecord rec_;
  PolicyOutput out_;
  EpisodeMetrics metrics_;
  std::int64_t episode_ = 0;
  std::int64_t step_ = 0;
  double mixing_beta_ = 1.0;
  std::int64_t episode_start_ns_ = 0;

  // Acting side: the policy the control thread uses; replaced between steps.
  std::shared_ptr<const EnsemblePolicy> acting_;
  // Training side: its own copy of the parameters and the optimiser.
  std::unique_ptr<EnsemblePolicy> training_policy_;
  std::unique_ptr<PolicyTrainer> trainer_;
  Rng shuffle_rng_;

  mutable std::mutex publish_mutex_;
  std::shared_ptr<const EnsemblePolicy> published_;  // guarded by publish_mutex_
  std::vector<double> published_optimizer_state_;    // guarded by publish_mutex_
  std::atomic<std::int64_t> published_version_{0};
  std::int64_t acting_version_ = 0;
  bool normalization_fitted_ = false;

  mutable std::mutex progress_mutex_;
  TrainingProgress progress_;  // guarded by progress_mutex_

  void install_locked(PreparedPolicy&& prepared);
  /// Throws std::runtime_error unless training is idle; `lock` must own work_mutex_.
  void require_idle(const char* what) const;

  mutable std::mutex work_mutex_;
  std::condition_variable work_cv_;
  std::int64_t pending_rows_ = -1;  // rows of the epoch waiting for the thread, -1 for none
  bool busy_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace cubedagger
