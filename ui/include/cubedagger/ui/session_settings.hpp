#pragma once
// What the operator chooses for a teaching session (robot or simulated task, method, teacher and
// the paper's parameters), persisted between runs with QSettings.

#include <QSettings>
#include <QString>
#include <QStringList>
#include <optional>
#include <utility>

#include "cubedagger/engine.hpp"
#include "cubedagger/presets.hpp"
#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::ui {

struct SessionSettings {
  /// The task's preset (apply_task_defaults): the paper's simulation study on the pendulum.
  SessionSettings() { apply_task_defaults(); }

  QString task = QStringLiteral("pendulum");   ///< a simulated task or "scoop" (scooping robot)
  QString method = QStringLiteral("C3");       ///< EV1 EV2 C1 C2 C3 or a baseline
  QString teacher = QStringLiteral("expert");  ///< expert | human | spacemouse | keyboard
  // The network and the learning settings below come from the task's preset
  // (cubedagger/presets.hpp) through apply_task_defaults().
  int heads = 0;   ///< K
  QString hidden;  ///< shared hidden layers
  double learning_rate = 0;
  double delta_bar = 0.1;  ///< switching threshold (EV1 uses 1)
  double sigma_bar = 0;
  double noise_time_constant_s = 3.0;
  double eps = 0;
  int itp_budget = 0;
  int batch_size = 0;
  /// The learning settings where the studio's scooping robot departs from the paper, because
  /// they measurably teach better (docs/learning.md, "Rung (a), third pass"): the action space
  /// ("target": the target pose, the paper's; "rate": the target's rate, -1..1 per dimension, as
  /// a SpaceMouse drives it; the scooping robot only), the beta of the beta-NLL (0: the paper's
  /// Gaussian NLL) and the passes over the dataset per episode (1: the paper's). The scooping
  /// robot's preset (scoop-protocol) holds the departures, every other task's the paper's values.
  QString action;
  double nll_beta = 0;
  int epochs_per_episode = 0;
  /// The input normalisation and AdaTerm's bias correction, which the session dialog does not
  /// offer: empty takes the task's preset (learning_preset()); a resumed session holds its file's.
  std::optional<InputNormalization> normalization;
  std::optional<BiasCorrection> bias_correction;
  int seed = 0;
  double rate_hz = 30;
  int episode_steps = 0;  ///< 0: the task's own
  int auto_episodes = 0;  ///< offscreen runs: episodes to teach (0 = operator drives)
  int auto_evaluate_every = 0;
  /// Offscreen runs: lockstep (session::LoopConfig::lockstep); on the simulated scooping robot
  /// also scoop-study's seeds, camera and clocks, so that the session is a trial of it.
  bool lockstep = false;
  /// The real path (scooping robot): "HOST:PORT" of a robot over the UDP robot link (empty: the
  /// simulated robot in this process), the camera (a device index such as "0", a video file or
  /// a stream URL; empty: the simulated robot's onboard camera) and the image encoder ("builtin"
  /// or the path of an ONNX file).
  QString robot;
  /// The robot link's key file (32 bytes, mode 0600), the one the robot side reads; empty: the
  /// insecure zero key, which only a robot side started with --insecure takes.
  QString robot_key;
  /// The pose in the state of a robot over the link: "commanded" (the target sent last, as the
  /// simulated robot's) or "measured" (the pose the robot reports).
  QString robot_pose = QStringLiteral("commanded");
  /// The robot's profile file (workspace box, speed limits, largest step, home pose; empty: the
  /// simulated scooping robot's bounds and the link's default step).
  QString robot_profile;
  QString camera;
  QString encoder = QStringLiteral("builtin");
  /// A state is never built from a camera frame older than this (ms); the tick holds with
  /// "camera frame late". 0: derived from the camera's frame interval and the encoder's time
  /// (CameraVisualState::set_max_frame_age_s).
  double frame_age_bound_ms = 0;
  QString record_path;  ///< record every step into this session file (empty: do not)
  bool resume = false;  ///< record_path holds a session to continue (dataset, policy, episodes)
  /// A recorded session with a camera keeps its newest frame every this many steps, scaled to
  /// 160 px and JPEG-encoded, for the replay (0: none). docs/sessions.md gives the cost.
  int record_frames = 1;

  /// The learning preset of the task (cubedagger/presets.hpp): the protocol's on the scooping
  /// robot (scoop-protocol), the paper's simulation study elsewhere (simulation-study).
  LearningPreset preset() const;
  /// Reset the method's own parameters (Delta_bar, sigma_bar, T) to the paper's values, but for
  /// CubeDAgger (C3) on the scooping robot with rate actions sigma_bar 1 (default_sigma_bar).
  void apply_method_defaults();
  /// sigma_bar's default: the method's (the paper's 0.1), or 1 for C3 on the scooping robot with
  /// rate actions, a departure: the threshold is in action units and with rate actions 0.1 is a
  /// tenth of one period's travel (docs/learning.md, "Rung (a), fourth pass": C3 scooped all
  /// three balls alone in 0 of 15 final tests at 0.1 and 10 of 15 at 1).
  double default_sigma_bar() const;
  bool sigma_bar_is_papers() const;
  /// The paper's network for the task: 512/256, learning rate 1e-4 and 8 ITP iterations on the
  /// (simulated) robot, 100/100, 1e-3 and 16 in simulation; and the learning departures of the
  /// scooping robot (apply_learning_defaults).
  void apply_task_defaults();
  /// The studio's action space, beta-NLL and passes per episode for the task: on the scooping
  /// robot rate actions, beta 1 and 10 passes (departures from the paper, see `action`); on
  /// every other task the paper's values ("target", which only the scooping robot reads, 0, 1).
  void apply_learning_defaults();
  /// Whether each of the three learning settings is the paper's (false: a departure).
  bool action_is_papers() const { return action == QStringLiteral("target"); }
  bool nll_beta_is_papers() const { return nll_beta == 0; }
  bool epochs_are_papers() const { return epochs_per_episode == 1; }
  /// Every departure from the paper the session's engine uses (paper_departures), as "rate
  /// actions, beta-NLL 1, 10 passes per episode, sigma_bar 1, adaptive bias correction
  /// (departures from the paper)", or "the paper's learning settings": for the unattended run's
  /// header; `brief` for the window's session line ("departures: rate, β-NLL 1, ...").
  QString learning_summary(bool brief = false) const;
  /// Throws std::invalid_argument naming the bad field and its range.
  void validate() const;
  EngineConfig engine_config() const;
  /// `robot` split into host and port; throws std::invalid_argument naming the form to use.
  std::pair<QString, int> robot_address() const;
  session::LoopConfig loop_config() const;

  void save(QSettings& s) const;
  static SessionSettings load(QSettings& s);
};

/// Every method name the engine knows (EV1 EV2 C1 C2 C3 first).
QStringList method_names();

}  // namespace cubedagger::ui
