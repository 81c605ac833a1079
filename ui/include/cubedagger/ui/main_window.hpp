#pragma once
// The operator's main window. The teaching loop and the learning engine run on their own
// threads; this window draws the loop's newest snapshot from a display-rate timer and never waits
// for either of them.

#include <QElapsedTimer>
#include <QImage>
#include <QMainWindow>
#include <QStringList>
#include <QTimer>
#include <functional>
#include <memory>
#include <stdexcept>
#include <vector>

#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/evaluations_view.hpp"
#include "cubedagger/ui/history.hpp"
#include "cubedagger/ui/session_settings.hpp"

class QAction;
class QLabel;
class QScrollArea;
class QTabWidget;
class QToolBar;
class QVBoxLayout;

namespace cubedagger::ui {

class DevicePanel;
class DimensionStrip;
class ImageView;
class KeyboardInput;
class MetricsPlot;
class SafetyControls;
class WeightBars;

/// What the scene view has cost so far (for --measure).
struct SceneViewStats {
  bool three_d = false;  ///< rendered by MuJoCo on a thread of its own
  std::int64_t frames = 0;
  double render_cpu_s = 0;  ///< CPU time of the render thread
  double last_render_ms = 0;
  QString renderer, error;
};

/// Builds sessions from settings: the program decides which tasks, robots and devices exist.
class SessionFactory {
 public:
  virtual ~SessionFactory() = default;
  virtual QStringList tasks() const = 0;
  virtual QStringList teachers() const = 0;
  /// Throws std::exception with a message a person can act on. `keyboard` is the window's
  /// keyboard device, for the "keyboard" teacher.
  virtual std::unique_ptr<session::TeachingLoop> create(
      const SessionSettings& settings, std::shared_ptr<KeyboardInput> keyboard) = 0;
  /// An image of the simulated scene for the snapshot (null when the session has none). Called
  /// on the GUI thread at display rate.
  virtual QImage render_scene(const session::Snapshot& snapshot, QSize size) {
    (void)snapshot;
    (void)size;
    return {};
  }
  /// Why the scene view shows no image (empty while it renders).
  virtual QString scene_status() const { return QStringLiteral("No scene view for this session"); }
  /// Mouse over the scene view: action 0 rotates, 1 moves, 2 zooms (dx, dy as fractions of the
  /// view's height); -1 resets the camera.
  virtual void scene_mouse(int action, double dx, double dy) {
    (void)action;
    (void)dx;
    (void)dy;
  }
  virtual SceneViewStats scene_stats() const { return {}; }
  /// Opens the SpaceMouse settings screen (modal); false when this build has no SpaceMouse.
  virtual bool open_spacemouse_settings(QWidget* parent) {
    (void)parent;
    return false;
  }
  /// Called when a session ends (the factory may release what it made for it).
  virtual void session_closed() {}
  /// Moves the session's robot to its home pose over the link while the loop holds; returns what
  /// it did for the status bar (empty: this session has no such robot).
  virtual QString robot_home() { return {}; }
  /// Called once the session's loop runs, before its first episode (e.g. to resume a recorded
  /// session into it). Returns a message for the status bar; throws std::exception on failure.
  virtual QString prepare(session::TeachingLoop& loop) {
    (void)loop;
    return {};
  }
  /// Called after the session's loop stopped, before it is destroyed (e.g. to store the last
  /// policy and close the session file). Returns a problem to show, or an empty string.
  virtual QString session_stopped(const session::TeachingLoop& loop) {
    (void)loop;
    return {};
  }
  /// The results the session file kept from before this run (a resumed session), read by
  /// prepare(); empty for a new session.
  virtual EarlierResults earlier_results() const { return {}; }
  /// Recording of the running session into a session file (see docs/sessions.md).
  virtual bool can_record() const { return false; }
  /// Record into `path` from the next episode on; empty: stop at the end of the running one.
  /// Throws std::exception with a message a person can act on.
  virtual void set_recording(const QString& path) {
    (void)path;
    throw std::runtime_error("this build cannot record sessions");
  }
  virtual QString recording_path() const { return {}; }
  /// What is wrong with the recording (empty when it is fine or off).
  virtual QString recording_problem() const { return {}; }
  /// The settings of a recorded session, to resume it (resume = true, record_path = path).
  /// Throws std::exception naming the problem.
  virtual SessionSettings recorded_settings(const QString& path) {
    (void)path;
    throw std::runtime_error("this build cannot read sessions");
  }
};

/// How the window asks the operator a question: returns the index of the chosen answer in
/// `answers`, or -1 when the question was dismissed. Tests and unattended runs install their own.
using QuestionHandler =
    std::function<int(const QString& title, const QString& text, const QStringList& answers)>;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  /// `settings_store` persists the session settings and window layout between runs.
  MainWindow(SessionFactory& factory, QSettings& settings_store, QWidget* parent = nullptr);
  ~MainWindow() override;

  /// Start a session (replacing a running one). On failure the window shows the reason in its
  /// error banner and returns false.
  bool start_session(const SessionSettings& settings);
  void end_session();

  session::TeachingLoop* loop() const { return loop_.get(); }
  const SessionSettings& settings() const { return settings_; }
  const StepHistory& history() const { return history_; }
  WeightBars* weight_bars() const { return weights_; }
  MetricsPlot* metrics() const { return metrics_; }
  /// The agent-alone evaluations over the session (a tab beside the episode metrics).
  EvaluationsView* evaluations() const { return evaluations_; }
  QTabWidget* plot_tabs() const { return plot_tabs_; }
  DevicePanel* device_panel() const { return devices_; }
  const std::vector<DimensionStrip*>& strips() const { return strips_; }
  QString error_text() const;
  QString loop_status_text() const;
  /// The status bar's phase text (phase, episode, stop, why the robot holds).
  QString phase_text() const;
  std::shared_ptr<KeyboardInput> keyboard() const { return keyboard_; }

  /// Display-rate frames drawn so far (a frame = one timer tick that found a new snapshot).
  std::int64_t frames() const { return frames_; }
  SessionFactory& factory() const { return factory_; }
  /// File operations without dialogs (the menu actions ask for a path and call these). Errors go
  /// to the banner; the return value says whether it worked (loads complete between episodes).
  bool save_policy_to(const QString& path);
  bool load_policy_from(const QString& path);
  bool save_dataset_to(const QString& path);
  /// `replace`: the loaded rows take the place of the session's dataset; otherwise they are
  /// appended to it.
  bool load_dataset_from(const QString& path, bool replace = false);
  /// Start recording into `path` (empty: stop recording). Errors go to the banner.
  bool record_to(const QString& path);
  /// Start a session that continues the recorded session in `path`.
  bool resume_from(const QString& path);
  /// Open the recorded session in `path` in a replay window of its own (the session here goes
  /// on). Errors go to the banner.
  bool open_replay(const QString& path);
  void set_display_rate(double hz);
  void set_question_handler(QuestionHandler handler) { ask_ = std::move(handler); }
  /// Whether the running session may be thrown away (asks when it holds unsaved work).
  bool confirm_discard(const QString& what);
  /// `path` with `suffix` added when it has none (saved files then show in the load dialogs).
  static QString with_suffix(const QString& path, const QString& suffix);

 public slots:
  void new_session();
  void start_episode();
  void toggle_pause();
  void end_episode();
  void evaluate();
  void set_protective_stop(bool latched);
  void save_policy();
  void load_policy();
  void save_dataset();
  void load_dataset();
  void resume_session();
  void replay_session();
  void toggle_recording(bool on);
  /// Read the newest snapshot and redraw (the display timer calls it).
  void refresh();

 signals:
  void snapshot_drawn(qint64 tick);
  void session_started();

 protected:
  void closeEvent(QCloseEvent* e) override;

 private:
  void build_actions();
  // The actions the menus show but no member keeps.
  struct SessionActions {
    QAction *replay, *quit;
  };
  SessionActions build_session_actions();
  QAction* spacemouse_action();
  QAction* home_action();
  void fill_toolbar(QToolBar* tb);
  void build_layout();
  // The main splitter's three columns, left to right, and the status bar.
  QWidget* build_views(QWidget* split);
  QWidget* build_steering(QWidget* split);
  QWidget* build_metrics(QWidget* split);
  void build_status_bar();
  void rebuild_strips(int action_dim, int heads);
  void show_error(const QString& text);
  void show_info(const QString& text);
  void update_actions(const session::Snapshot* s);
  // The steps of refresh(): the step's weights and traces, the camera feed, the 3-D scene, and
  // (at 4 Hz) the status bar.
  void show_step(const session::Snapshot& s);
  void show_camera(const session::Snapshot& s);
  void show_scene(const session::Snapshot& s);
  void show_status(const session::Snapshot& s, bool in_ep);
  QString phase_status(const session::Snapshot& s, bool in_ep) const;
  QString file_dir(const char* key) const;
  /// Pauses a running episode or agent-alone run before a modal dialog opens.
  void pause_for_dialog();
  /// Qt's own file dialogs (never the desktop's native ones), after pause_for_dialog().
  QString open_file_name(const QString& title, const QString& dir, const QString& filter);
  QString save_file_name(const QString& title, const QString& dir, const QString& filter);

  SessionFactory& factory_;
  QSettings& store_;
  SessionSettings settings_;
  std::unique_ptr<session::TeachingLoop> loop_;
  std::shared_ptr<KeyboardInput> keyboard_;
  StepHistory history_{300};
  QTimer display_timer_;
  std::uint64_t last_version_ = 0;
  std::int64_t frames_ = 0;
  devices::Frame camera_frame_;
  cv::Mat camera_scaled_;
  QElapsedTimer text_clock_;  // the text panels are set at 4 Hz
  session::Phase last_phase_ = session::Phase::kIdle;
  bool last_stop_ = false;

  WeightBars* weights_ = nullptr;
  MetricsPlot* metrics_ = nullptr;
  EvaluationsView* evaluations_ = nullptr;
  QTabWidget* plot_tabs_ = nullptr;
  DevicePanel* devices_ = nullptr;
  ImageView* camera_view_ = nullptr;
  ImageView* scene_view_ = nullptr;
  QLabel* banner_ = nullptr;
  QLabel* session_label_ = nullptr;
  QLabel* phase_label_ = nullptr;
  QLabel* loop_label_ = nullptr;
  QLabel* train_label_ = nullptr;
  QWidget* strips_box_ = nullptr;
  QVBoxLayout* strips_layout_ = nullptr;
  std::vector<DimensionStrip*> strips_;

  QAction *new_act_, *start_act_, *pause_act_, *end_act_, *eval_act_, *stop_act_, *release_act_;
  SafetyControls* safety_ = nullptr;
  QAction *save_policy_act_, *load_policy_act_, *save_data_act_, *load_data_act_;
  QAction *record_act_ = nullptr, *resume_act_ = nullptr;
  QuestionHandler ask_;
};

}  // namespace cubedagger::ui
