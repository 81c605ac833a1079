#pragma once
// The paper's real-robot protocol on the simulated scooping robot (docs/scooping.md): teaching
// episodes with a teacher, the agent tested alone every few episodes and at the end of each trial
// on seeds disjoint from the teaching seeds, several trials per condition. Synchronous (training
// between episodes, each step's state from that step's own frame): a run is bit-reproducible on
// the same build and CPU. Results are written as they go; a finished trial is never redone.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "cubedagger/engine.hpp"
#include "cubedagger/names.hpp"
#include "cubedagger/presets.hpp"
#include "cubedagger/scoop/protocol.hpp"
#include "cubedagger/scoop/scoop_expert.hpp"

namespace cubedagger::study {

/// What the learner sees (the rungs of docs/learning.md).
enum class ScoopState : std::uint8_t {
  kPrivileged = 0,   ///< measured pose + ball positions (15), no camera
  kVisual = 1,       ///< the paper's 902-D state: pose, 384 image features, 512 reservoir
  kBlind = 2,        ///< kVisual with the image features zeroed (pose and reservoir remain)
  kVisualBalls = 3,  ///< kVisual and the balls' exact positions (911): a rung, not a robot's state
};
/// Its names in the form of the engine's one table (cubedagger/names.hpp).
std::span<const EnumName<ScoopState>> enum_names(ScoopState);
/// "privileged", "visual", "blind" or "visual-balls".
const char* to_string(ScoopState s);
/// Throws std::invalid_argument naming the choices.
ScoopState scoop_state_from_string(const std::string& name);
/// Whether the state holds the camera's image features (what --blind-final-tests zeroes).
bool has_image_features(ScoopState s);

struct ScoopStudyOptions {
  /// The study's defaults: the "scoop-study" preset (cubedagger/presets.hpp).
  ScoopStudyOptions() { apply_preset(LearningPreset::kScoopStudy); }
  /// Set the network and the learning settings of a preset: hidden, heads, lr, optimizer, bias
  /// correction, ITP, passes, normalisation, multiplier rate, beta-NLL, the action space and
  /// sigma_bar (CubeDAgger's under the preset, for every condition, as --sigma-bar gives it).
  void apply_preset(LearningPreset preset);

  std::filesystem::path out;
  /// Conditions: EV1 (EnsembleDAgger, deployed as the ensemble mean), C3-white (CubeDAgger with
  /// white noise, T -> 0), C3 (CubeDAgger), and BC (the expert always acts).
  std::vector<std::string> conditions{"EV1", "C3-white", "C3"};
  /// Teachers: "expert" (the scripted expert) and "human" (the simulated human: the scripted
  /// expert answering after a reaction delay, with Gaussian noise).
  std::vector<std::string> teachers{"expert"};
  /// The scripted expert behind both teachers (docs/learning.md): field, a smooth function of the
  /// state; reactive, the same with sharp switches; phased, the phase machine of the first studies.
  scoop::ScoopExpertKind expert = scoop::ScoopExpertKind::kField;
  /// The expert's labels move the current target toward its goal by at most the robot's speed
  /// limits per step, as a person with a rate-controlled SpaceMouse gives them (the paper's
  /// teacher); false: the expert's absolute goals.
  bool expert_rate_limited = true;
  int trials = 3;
  int episodes = 30;  ///< teaching episodes per trial
  int steps = 1800;   ///< control steps per episode (60 s at 30 Hz)
  int test_every = 5;
  int final_tests = 5;
  bool test_untrained = false;  ///< also test the untrained agent (before episode 1)
  /// A test episode ends once all three balls counted (the score never falls).
  bool end_test_when_done = true;
  /// >= 0: a teaching episode ends this many steps after all three balls counted (a departure:
  /// the paper's episodes last 1800 steps); -1 keeps the full episode.
  int end_teaching_after_done = -1;
  ScoopState state = ScoopState::kVisual;
  bool measured_pose =
      false;  ///< the measured torso pose in the state (false: the commanded target)
  /// With kPrivileged: the balls in the net (torso) frame instead of the world frame.
  bool balls_in_net_frame = false;
  /// What the action is: the target pose (the paper's) or its rate (docs/learning.md).
  scoop::ScoopActionMode action;
  /// The agent alone executes its heads' mean in every condition (false: EnsembleDAgger's
  /// conditions the mean, CubeDAgger's the consensus of the agent's candidates, the paper's).
  bool deploy_mean = false;
  int camera_width = scoop::kProtocolCameraWidth, camera_height = scoop::kProtocolCameraHeight;
  /// The image encoder of the visual states: "builtin", "builtin-spatial" or an ONNX file.
  std::string encoder = "builtin";
  std::vector<int> hidden{512, 256};
  int heads = 10;
  double lr = 1e-4;
  OptimizerKind optimizer = OptimizerKind::kAdaTerm;  ///< the paper's; Adam is a departure
  int epochs_per_episode = 1;                         ///< the paper: 1
  int itp_budget = 8;
  InputNormalization normalization = InputNormalization::kNone;  ///< the paper's
  double normalization_floor = 1e-3;  ///< smallest std the normalisation divides by
  BiasCorrection bias_correction = BiasCorrection::kAdaptive;  ///< a departure (docs/learning.md)
  double nll_beta = 0;  ///< the paper's plain NLL; 1: beta-NLL (a departure, docs/learning.md)
  double multiplier_lr_scale = 1.0;  ///< the paper: every parameter at the same rate
  /// sigma_bar of every condition: EnsembleDAgger's uncertainty threshold, and in CubeDAgger the
  /// target of the controlled uncertainty and the scale sigma_bar / 3 of the expert's weight. In
  /// units of the action: the paper's 0.1 was set for target-pose actions.
  double sigma_bar = 0.1;
  double human_delay_ms = 200;
  double human_noise = 0.05;
  /// The simulated human anticipates its own reaction delay (scoop::AnticipatingScoopTeacher);
  /// false: it labels the state it saw, late (the scripted expert then stops scooping).
  bool human_anticipates = true;
  /// > 0: perturbed demonstrations (a departure): a smooth AR(1) deviation of this stationary std
  /// (normalised units) is added to the executed action of teaching episodes; labels stay clean.
  double teach_noise = 0;
  std::uint64_t seed = 0;
  int jobs = 1;  ///< trials run side by side
  bool progress = true;
  /// Write test_N_trace.csv per test, every 5th step: the agent's pose (x_), its target (the
  /// state's, t_), its executed action (a_), the expert's label in the agent's state (e_) and the
  /// mean of the agent's heads (m_; the executed action of the switching rules).
  bool trace_tests = false;
  /// With the visual state: repeat every final test on its seed with the image features zeroed
  /// (the trained policy unchanged). A policy that still scoops replays a memorised path.
  bool blind_final_tests = false;
  /// What takes the image features' place in those control tests (docs/results.md, controls).
  enum class ControlFeatures : std::uint8_t {
    kZero,       ///< zero, in the state and the reservoir's input (outside the training range)
    kMean,       ///< the policy's own training-set mean of the features, every step
    kOtherSeed,  ///< the same step of the test run just before (another seed's episode)
  } control_features = ControlFeatures::kZero;
  /// The command line after the executable, for DIR/build.json and DIR/runs.log (not an option:
  /// a study resumed with another spelling of the same options is the same study).
  std::vector<std::string> command;
  /// Where the balls start (ScoopConfig::balls); in-view is the paper's.
  scoop::BallLayout balls = scoop::BallLayout::kAround;
};

std::span<const EnumName<ScoopStudyOptions::ControlFeatures>> enum_names(
    ScoopStudyOptions::ControlFeatures);
const char* to_string(ScoopStudyOptions::ControlFeatures c);  ///< "zero", "mean", "other-seed"
/// Throws std::invalid_argument naming the choices.
ScoopStudyOptions::ControlFeatures control_features_from_string(const std::string& name);

/// One test of the agent alone.
struct ScoopTest {
  int after_episode = 0;  ///< teaching episodes behind the policy
  bool final_test = false;
  std::uint64_t env_seed = 0;
  int steps = 0;
  int score = 0;
  /// A control test: the trained visual policy with the 384 image features zeroed, on the seed
  /// of the final test before it (ScoopStudyOptions::blind_final_tests).
  bool features_zeroed = false;
  /// Mean over the test's steps and the six dimensions of |a - a^e|: the executed action against
  /// the scripted expert's label in the agent's own state (the error on the states the agent's
  /// own actions lead to, which the dataset does not hold).
  double label_error = 0;
};

struct ScoopEpisode {
  int episode = 0;  ///< 1-based
  int steps = 0;
  int score = 0;  ///< balls scooped while teaching
  double diff = 0;
  /// Per pose axis (x, y, z, roll, pitch, yaw): the mean over the episode's steps of
  /// |a_i - a^c_i|, the teacher's label against the executed action (diff is their mean).
  std::array<double, scoop::kPoseDim> diff_axis{};
  double expert_share = 0;
  std::int64_t rows = 0;
  double train_loss = 0;  ///< mean loss of the epoch after the episode
  /// Mean over up to 2000 evenly spaced dataset rows and the dimensions of |mean_k mu_k - a|:
  /// how well the trained ensemble's mean fits the recorded actions.
  double fit_error = 0;
  /// The same over the rows where the teacher moved the target (by more than half the speed
  /// limit in some dimension): most rows hold still once the balls are in, and fit_error alone
  /// hides a mean that has not learnt the motion (docs/learning.md).
  double fit_error_moving = 0;
  double collect_s = 0, train_s = 0;
};

struct ScoopTrialResult {
  std::vector<ScoopEpisode> episodes;
  std::vector<ScoopTest> tests;
  /// With trace_tests: per test index, a CSV of every 5th step (pose, action, the expert's label).
  std::vector<std::pair<int, std::string>> traces;
  double wall_s = 0;
};

/// The engine configuration of a condition (throws std::invalid_argument for an unknown one).
EngineConfig scoop_engine_config(const ScoopStudyOptions& o, const std::string& condition,
                                 int state_dim, std::uint64_t seed);

/// Run one trial (no files). `on_step` is called after every control step (progress); `on_end`
/// with the trained engine (its dataset and policy) once the last test ran.
ScoopTrialResult run_scoop_trial(const ScoopStudyOptions& o, const std::string& condition,
                                 const std::string& teacher, int trial,
                                 const std::function<void()>& on_step = {},
                                 const std::function<void(const ScoopTrialResult&)>& on_change = {},
                                 const std::function<void(const Engine&)>& on_end = {});

/// Seeds of the teaching episodes and of the tests (disjoint streams).
std::uint64_t scoop_teaching_seed(std::uint64_t seed, int trial, int episode);
std::uint64_t scoop_test_seed(std::uint64_t seed, int trial, int test_index);

/// Run every missing trial under o.out (resumable), then write the report. Returns 0 on success.
int run_scoop_study(const ScoopStudyOptions& o);

/// Table (markdown) and figure (PNG, SVG) from a study directory.
void write_scoop_report(const std::filesystem::path& dir);

}  // namespace cubedagger::study
