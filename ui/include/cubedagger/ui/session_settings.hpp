#pragma once
// What the operator chooses for a teaching session (robot or simulated task, method, teacher and
// the paper's parameters), persisted between runs with QSettings.

#include <QSettings>
#include <QString>
#include <QStringList>
#include <utility>

#include "cubedagger/engine.hpp"
#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::ui {

struct SessionSettings {
  QString task = QStringLiteral("pendulum");   ///< a simulated task or "scoop" (scooping robot)
  QString method = QStringLiteral("C3");       ///< EV1 EV2 C1 C2 C3 or a baseline
  QString teacher = QStringLiteral("expert");  ///< expert | human | spacemouse | keyboard
  int heads = 10;                              ///< K
  QString hidden = QStringLiteral("100,100");  ///< shared hidden layers
  double learning_rate = 1e-3;
  double delta_bar = 0.1;  ///< switching threshold (EV1 uses 1)
  double sigma_bar = 0.1;
  double noise_time_constant_s = 3.0;
  double eps = 1e-3;
  int itp_budget = 16;
  int batch_size = 50;
  int seed = 0;
  double rate_hz = 30;
  int episode_steps = 0;  ///< 0: the task's own
  int auto_episodes = 0;  ///< offscreen runs: episodes to teach (0 = operator drives)
  int auto_evaluate_every = 0;
  /// The real path (scooping robot): "HOST:PORT" of a robot over the UDP robot link (empty: the
  /// simulated robot in this process), the camera (a device index such as "0", a video file or
  /// a stream URL; empty: the simulated robot's onboard camera) and the image encoder ("builtin"
  /// or the path of an ONNX file).
  QString robot;
  QString camera;
  QString encoder = QStringLiteral("builtin");
  QString record_path;  ///< record every step into this session file (empty: do not)
  bool resume = false;  ///< record_path holds a session to continue (dataset, policy, episodes)

  /// Reset the method's own parameters (Delta_bar, sigma_bar, T) to the paper's values.
  void apply_method_defaults();
  /// The paper's network for the task: 512/256, learning rate 1e-4 and 8 ITP iterations on the
  /// (simulated) robot, 100/100, 1e-3 and 16 in simulation.
  void apply_task_defaults();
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
