#include "cubedagger/ui/main_window.hpp"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QPainter>
#include <QPushButton>
#include <QScrollArea>
#include <QSplitter>
#include <QStatusBar>
#include <QTabWidget>
#include <QToolBar>
#include <QToolButton>
#include <QVBoxLayout>

#include <opencv2/imgproc.hpp>

#include "cubedagger/serialization.hpp"
#include "cubedagger/session/dataset_io.hpp"
#include "cubedagger/ui/device_panel.hpp"
#include "cubedagger/ui/dimension_strip.hpp"
#include "cubedagger/ui/image_view.hpp"
#include "cubedagger/ui/keyboard_input.hpp"
#include "cubedagger/ui/metrics_plot.hpp"
#ifdef CUBEDAGGER_UI_HAS_REPLAY
#include "cubedagger/ui/replay_window.hpp"
#endif
#include "cubedagger/ui/safety_controls.hpp"
#include "cubedagger/ui/session_dialog.hpp"
#include "cubedagger/ui/theme.hpp"
#include "cubedagger/ui/weight_bars.hpp"

namespace cubedagger::ui {
namespace {

// A camera frame as an image that fits `box`, in the 32-bit format the window paints in (shrunk
// by OpenCV's bilinear filter, which costs a fraction of QImage's smooth scaling, and converted
// from BGR once here instead of on every paint).
QImage to_qimage(const cv::Mat& bgr, QSize box, cv::Mat& scratch) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return {};
  const QSize fit = QSize(bgr.cols, bgr.rows).scaled(box, Qt::KeepAspectRatio);
  const cv::Mat* src = &bgr;
  if (fit.isValid() && !fit.isEmpty() && fit.width() < bgr.cols) {
    cv::resize(bgr, scratch, cv::Size(fit.width(), fit.height()), 0, 0, cv::INTER_LINEAR);
    src = &scratch;
  }
  QImage out(src->cols, src->rows, QImage::Format_RGB32);  // bytes B, G, R, 255 per pixel
  cv::Mat dst(src->rows, src->cols, CV_8UC4, out.bits(), std::size_t(out.bytesPerLine()));
  cv::cvtColor(*src, dst, cv::COLOR_BGR2BGRA);
  return out;
}

// A small legend: coloured swatches for the trace series, aligned with the traces when there is
// room and wrapped onto a second row when there is not.
class Legend : public QWidget {
 public:
  explicit Legend(QWidget* parent) : QWidget(parent) { setFixedHeight(kRow); }

 protected:
  void resizeEvent(QResizeEvent*) override {
    const int rows = layout_items(nullptr);
    if (height() != rows * kRow) setFixedHeight(rows * kRow);
  }
  void paintEvent(QPaintEvent*) override {
    QPainter p(this);
    p.setRenderHint(QPainter::Antialiasing);
    layout_items(&p);
  }

 private:
  static constexpr int kRow = 20;
  // Lays the items out (and paints them when `p` is given); returns the rows used.
  int layout_items(QPainter* p) const {
    struct Item {
      QString text;
      QColor color;
      double width;
    };
    const Item items[] = {{tr("expert a"), theme::expert(), 2.5},
                          {tr("agent candidates"), theme::agent(2, 5), 1.2},
                          {tr("executed a^c"), theme::executed(), 3.4},
                          {tr("p history (log scale)"), theme::agent_mean(), 1.4}};
    const QFontMetricsF fm(font());
    double total = 0;
    for (const auto& it : items) total += 40 + fm.horizontalAdvance(it.text);
    // Under the traces (they start 158 px in) when everything fits there.
    const double start = total + 156 <= width() ? 156 : 4;
    double x = start;
    int row = 0;
    for (const auto& it : items) {
      const double w = 40 + fm.horizontalAdvance(it.text);
      if (x > start && x + w - 13 > width()) {
        x = start;
        ++row;
      }
      if (p) {
        const double y = row * kRow + kRow / 2.0;
        p->setPen(QPen(it.color, it.width));
        p->drawLine(QPointF(x, y), QPointF(x + 22, y));
        p->setPen(theme::text_dim());
        p->drawText(QPointF(x + 27, y + fm.ascent() / 2 - 1), it.text);
      }
      x += w;
    }
    return row + 1;
  }
};

}  // namespace

MainWindow::MainWindow(SessionFactory& factory, QSettings& settings_store, QWidget* parent)
    : QMainWindow(parent), factory_(factory), store_(settings_store) {
  setObjectName("mainWindow");
  setWindowTitle(tr("CubeDAgger Studio"));
  settings_ = SessionSettings::load(store_);
  keyboard_ = std::make_shared<KeyboardInput>();
  qApp->installEventFilter(keyboard_.get());
  ask_ = [this](const QString& title, const QString& text, const QStringList& answers) {
    pause_for_dialog();
    QMessageBox box(QMessageBox::Question, title, text, QMessageBox::NoButton, this);
    std::vector<QAbstractButton*> buttons;
    for (int i = 0; i < answers.size(); ++i) {
      buttons.push_back(box.addButton(
          answers[i], i + 1 == answers.size() ? QMessageBox::RejectRole : QMessageBox::AcceptRole));
    }
    if (!buttons.empty()) box.setDefaultButton(static_cast<QPushButton*>(buttons.back()));
    box.exec();
    for (std::size_t i = 0; i < buttons.size(); ++i)
      if (box.clickedButton() == buttons[i]) return int(i);
    return -1;
  };
  build_actions();
  build_layout();
  if (!restoreGeometry(store_.value("window/geometry").toByteArray())) resize(1500, 900);
  connect(&display_timer_, &QTimer::timeout, this, &MainWindow::refresh);
  set_display_rate(60);
  display_timer_.start();
  update_actions(nullptr);
}

MainWindow::~MainWindow() {
  qApp->removeEventFilter(keyboard_.get());
  end_session();
}

void MainWindow::set_display_rate(double hz) {
  display_timer_.setInterval(std::max(1, int(1000.0 / std::max(1.0, hz))));
  display_timer_.setTimerType(Qt::PreciseTimer);
}

void MainWindow::build_actions() {
  auto* tb = addToolBar(tr("Session"));
  tb->setObjectName("sessionToolBar");
  tb->setMovable(false);
  tb->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
  auto* file = menuBar()->addMenu(tr("&Session"));
  const SessionActions extra = build_session_actions();
  QAction* spacemouse = spacemouse_action();
  QAction* home = home_action();
  file->addActions({new_act_, resume_act_, extra.replay, record_act_});
  file->addSeparator();
  file->addActions({start_act_, pause_act_, end_act_, eval_act_, stop_act_, release_act_, home});
  file->addSeparator();
  file->addActions({save_policy_act_, load_policy_act_, save_data_act_, load_data_act_});
  file->addSeparator();
  file->addAction(extra.quit);
  menuBar()->addMenu(tr("Se&ttings"))->addAction(spacemouse);
  fill_toolbar(tb);
}

// The session's actions (episodes, the protective stop, files, recording) into their members;
// returns the two the menus show but no member keeps.
MainWindow::SessionActions MainWindow::build_session_actions() {
  auto make = [&](const QString& text, const char* name, const QKeySequence& key, auto slot) {
    auto* a = new QAction(text, this);
    a->setObjectName(name);
    if (!key.isEmpty()) a->setShortcut(key);
    connect(a, &QAction::triggered, this, slot);
    return a;
  };
  new_act_ = make(tr("New session..."), "newSession", QKeySequence::New, &MainWindow::new_session);
  start_act_ = make(tr("Start episode"), "startEpisode", QKeySequence(Qt::CTRL | Qt::Key_Return),
                    &MainWindow::start_episode);
  pause_act_ = make(tr("Pause"), "pauseEpisode", QKeySequence(Qt::CTRL | Qt::Key_P),
                    &MainWindow::toggle_pause);
  end_act_ = make(tr("End episode"), "endEpisode", QKeySequence(Qt::CTRL | Qt::Key_E),
                  &MainWindow::end_episode);
  eval_act_ = make(tr("Evaluate agent"), "evaluate", QKeySequence(Qt::CTRL | Qt::Key_T),
                   &MainWindow::evaluate);
  safety_ = new SafetyControls(this);
  stop_act_ = safety_->stop_action();
  release_act_ = safety_->release_action();
  save_policy_act_ =
      make(tr("Save policy..."), "savePolicy", QKeySequence::Save, &MainWindow::save_policy);
  load_policy_act_ =
      make(tr("Load policy..."), "loadPolicy", QKeySequence::Open, &MainWindow::load_policy);
  save_data_act_ =
      make(tr("Save dataset..."), "saveDataset", QKeySequence(), &MainWindow::save_dataset);
  load_data_act_ =
      make(tr("Load dataset..."), "loadDataset", QKeySequence(), &MainWindow::load_dataset);
  resume_act_ = make(tr("Resume recorded session..."), "resumeSession", QKeySequence(),
                     &MainWindow::resume_session);
  QAction* replay = make(tr("Replay recorded session..."), "replaySession", QKeySequence(),
                         &MainWindow::replay_session);
  replay->setToolTip(
      tr("Scrub through a recorded session: its camera frames, weights, p_i, "
         "actions and scores (the session running here goes on)"));
  record_act_ = new QAction(tr("Record"), this);
  record_act_->setObjectName("recordSession");
  record_act_->setCheckable(true);
  record_act_->setShortcut(QKeySequence(Qt::CTRL | Qt::Key_R));
  record_act_->setToolTip(
      tr("Record every step, the episodes and policy snapshots into a session file (from the next "
         "episode on); the file can be resumed here or by cubedagger run --resume"));
  connect(record_act_, &QAction::triggered, this, &MainWindow::toggle_recording);
  QAction* quit = make(tr("Quit"), "quit", QKeySequence::Quit, &MainWindow::close);
  return {replay, quit};
}

QAction* MainWindow::spacemouse_action() {
  auto* spacemouse = new QAction(tr("SpaceMouse..."), this);
  spacemouse->setObjectName("spaceMouseSettings");
  spacemouse->setToolTip(
      tr("Axes, signs, scale, rate speed, dead zone and deadman, with a live "
         "preview of the puck"));
  connect(spacemouse, &QAction::triggered, this, [this] {
    pause_for_dialog();
    if (!factory_.open_spacemouse_settings(this))
      statusBar()->showMessage(tr("This build has no SpaceMouse support (libspnav)"), 8000);
  });
  return spacemouse;
}

// A robot over the link goes home only when asked (never as part of starting an episode).
QAction* MainWindow::home_action() {
  auto* home = new QAction(tr("Move the robot home"), this);
  home->setObjectName("robotHome");
  connect(home, &QAction::triggered, this, [this] {
    const QString done = factory_.robot_home();
    show_info(done.isEmpty() ? tr("This session's robot has no home move (a robot over the link "
                                  "has one)")
                             : done);
  });
  return home;
}

void MainWindow::fill_toolbar(QToolBar* tb) {
  tb->addAction(new_act_);
  tb->addAction(record_act_);
  tb->addSeparator();
  tb->addActions({start_act_, pause_act_, end_act_, eval_act_});
  tb->addSeparator();
  tb->addActions({save_policy_act_, load_policy_act_, save_data_act_, load_data_act_});
  auto* spacer = new QWidget(tb);
  spacer->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Preferred);
  tb->addWidget(spacer);
  tb->addAction(release_act_);
  tb->addAction(stop_act_);
  if (auto* b = qobject_cast<QToolButton*>(tb->widgetForAction(stop_act_))) {
    b->setObjectName("protectiveStopButton");
    b->setMinimumWidth(190);
    b->setStyleSheet(
        "QToolButton { background: #D0212A; color: white; font-weight: bold; padding: 6px 14px;"
        " border-radius: 4px; }"
        "QToolButton:checked { background: #7A0E14; border: 3px solid #FFD400; }");
  }
}

void MainWindow::build_layout() {
  auto* central = new QWidget(this);
  auto* outer = new QVBoxLayout(central);
  outer->setContentsMargins(6, 4, 6, 4);
  banner_ = new QLabel(central);
  banner_->setObjectName("errorBanner");
  banner_->setWordWrap(true);
  banner_->setStyleSheet(
      "QLabel { background: #FDECEC; color: #8A1016; border: 1px solid #D0212A;"
      " border-radius: 4px; padding: 6px; }");
  banner_->hide();
  outer->addWidget(banner_);

  auto* split = new QSplitter(Qt::Horizontal, central);
  split->setObjectName("mainSplitter");
  outer->addWidget(split, 1);

  QWidget* left = build_views(split);
  QWidget* middle = build_steering(split);
  QWidget* right = build_metrics(split);
  split->addWidget(left);
  split->addWidget(middle);
  split->addWidget(right);
  split->setStretchFactor(0, 3);
  split->setStretchFactor(1, 5);
  split->setStretchFactor(2, 3);
  split->setSizes({400, 700, 400});
  setCentralWidget(central);
  build_status_bar();
}

// Left: what the robot sees and the scene.
QWidget* MainWindow::build_views(QWidget* split) {
  auto* left = new QSplitter(Qt::Vertical, split);
  camera_view_ = new ImageView(tr("Camera"), left);
  camera_view_->setObjectName("cameraView");
  scene_view_ = new ImageView(tr("Scene"), left);
  scene_view_->setObjectName("sceneView");
  camera_view_->set_placeholder(tr("No session"));
  scene_view_->set_placeholder(tr("No session"));
  scene_view_->set_interactive(true);
  connect(scene_view_, &ImageView::camera_moved, this,
          [this](int action, double dx, double dy) { factory_.scene_mouse(action, dx, dy); });
  return left;
}

// Middle: who is steering, and each action dimension.
QWidget* MainWindow::build_steering(QWidget* split) {
  auto* middle = new QWidget(split);
  auto* ml = new QVBoxLayout(middle);
  ml->setContentsMargins(4, 0, 4, 0);
  auto* wt = new QLabel(
      tr("<b>Consensus weights</b> &mdash; one bar per agent candidate, one for the expert"),
      middle);
  ml->addWidget(wt);
  weights_ = new WeightBars(middle);
  ml->addWidget(weights_, 0);
  auto* dt = new QLabel(
      tr("<b>Per action dimension</b> &mdash; p<sub>i</sub>, &rho;<sub>i</sub> and the last 10 s"),
      middle);
  ml->addWidget(dt);
  ml->addWidget(new Legend(middle));
  auto* scroll = new QScrollArea(middle);
  scroll->setObjectName("stripsScroll");
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  strips_box_ = new QWidget(scroll);
  strips_layout_ = new QVBoxLayout(strips_box_);
  strips_layout_->setContentsMargins(0, 0, 0, 0);
  strips_layout_->setSpacing(4);
  strips_layout_->addStretch(1);
  scroll->setWidget(strips_box_);
  ml->addWidget(scroll, 1);
  return middle;
}

// Right: session metrics and device status.
QWidget* MainWindow::build_metrics(QWidget* split) {
  auto* right = new QWidget(split);
  auto* rl = new QVBoxLayout(right);
  rl->setContentsMargins(4, 0, 0, 0);
  // The agent alone over the session and the per-episode metrics, one tab each (the tab chosen
  // last is kept).
  plot_tabs_ = new QTabWidget(right);
  plot_tabs_->setObjectName("plotTabs");
  evaluations_ = new EvaluationsView(plot_tabs_);
  metrics_ = new MetricsPlot(plot_tabs_);
  plot_tabs_->addTab(evaluations_, tr("Agent alone"));
  plot_tabs_->addTab(metrics_, tr("Episodes"));
  plot_tabs_->setCurrentIndex(store_.value("window/plots_tab", 0).toInt());
  connect(plot_tabs_, &QTabWidget::currentChanged, this,
          [this](int i) { store_.setValue("window/plots_tab", i); });
  rl->addWidget(plot_tabs_, 1);
  devices_ = new DevicePanel(right);
  rl->addWidget(devices_, 0);
  return right;
}

void MainWindow::build_status_bar() {
  session_label_ = new QLabel(this);
  session_label_->setObjectName("sessionLabel");
  phase_label_ = new QLabel(this);
  phase_label_->setObjectName("phaseLabel");
  loop_label_ = new QLabel(this);
  loop_label_->setObjectName("loopLabel");
  loop_label_->setFont(theme::mono(font().pointSize()));
  train_label_ = new QLabel(this);
  train_label_->setObjectName("trainLabel");
  statusBar()->addWidget(session_label_, 1);
  statusBar()->addPermanentWidget(phase_label_);
  statusBar()->addPermanentWidget(train_label_);
  statusBar()->addPermanentWidget(loop_label_);
  session_label_->setText(tr("No session: Session > New session (Ctrl+N)"));
}

void MainWindow::rebuild_strips(int action_dim, int heads) {
  (void)heads;
  for (auto* s : strips_) {
    strips_layout_->removeWidget(s);
    delete s;
  }
  strips_.clear();
  for (int i = 0; i < action_dim; ++i) {
    auto* s = new DimensionStrip(i, &history_, strips_box_);
    // Few dimensions get tall traces; many share the column (and scroll past six).
    s->setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Expanding);
    s->setMaximumHeight(240);
    strips_layout_->insertWidget(i, s, 1);
    strips_.push_back(s);
  }
}

bool MainWindow::start_session(const SessionSettings& settings) {
  end_session();
  banner_->hide();
  try {
    loop_ = factory_.create(settings, keyboard_);
  } catch (const std::exception& e) {
    show_error(tr("The session could not start: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  settings_ = settings;
  settings_.save(store_);
  history_.clear();
  last_version_ = 0;
  camera_frame_ = devices::Frame{};
  rebuild_strips(loop_->action_dim(), loop_->heads());
  weights_->clear();
  metrics_->set_episodes(nullptr);
  metrics_->set_current(false, 0, 0, 0, false);
  camera_view_->set_placeholder(tr("Waiting for the first frame"));
  camera_view_->setVisible(loop_->camera() != nullptr);
  scene_view_->set_placeholder(tr("Waiting for the scene"));
  safety_->set_loop(loop_.get());
  loop_->set_result_sink(evaluations_->begin_session(settings.task));
  loop_->start();
  QString prepared;
  try {
    prepared = factory_.prepare(*loop_);
  } catch (const std::exception& e) {
    const QString why = QString::fromStdString(e.what());
    end_session();
    show_error(tr("The session could not start: %1").arg(why));
    return false;
  }
  evaluations_->set_earlier(factory_.earlier_results());
  session_label_->setText(
      tr("<b>%1</b> &middot; %2 &middot; teacher: %3 &middot; %4")
          .arg(settings.task, settings.method, settings.teacher, settings.learning_summary(true)));
  session_label_->setToolTip(settings.learning_summary(false));
  record_act_->setChecked(!factory_.recording_path().isEmpty());
  if (!prepared.isEmpty()) show_info(prepared);
  update_actions(nullptr);
  emit session_started();
  return true;
}

void MainWindow::end_session() {
  if (!loop_) return;
  safety_->set_loop(nullptr);
  loop_->stop();
  const QString problem = factory_.session_stopped(*loop_);
  loop_.reset();
  factory_.session_closed();
  if (record_act_) record_act_->setChecked(false);
  if (!problem.isEmpty()) show_error(problem);
  update_actions(nullptr);
}

bool MainWindow::confirm_discard(const QString& what) {
  if (!loop_) return true;
  const std::int64_t rows = loop_->engine().dataset().size();
  const auto s = loop_->snapshot();
  const bool taught = rows > 0 || (s && s->episodes && !s->episodes->empty());
  if (!taught) return true;
  const QString recorded = factory_.recording_path();
  const QString text =
      recorded.isEmpty()
          ? tr("%1 ends this session: its %2 dataset rows and its policy are not saved and will "
               "be lost. Save the policy or the dataset first, or record the session.")
                .arg(what)
                .arg(rows)
          : tr("%1 ends this session. It is recorded in %2 and can be resumed later "
               "(Session > Resume recorded session...).")
                .arg(what, recorded);
  return ask_(tr("End the session?"), text, {tr("End the session"), tr("Cancel")}) == 0;
}

void MainWindow::new_session() {
  SessionDialog d(settings_, factory_.tasks(), factory_.teachers(), this);
  pause_for_dialog();
  if (d.exec() != QDialog::Accepted) return;
  if (!confirm_discard(tr("Starting a new session"))) return;
  start_session(d.settings());
}

void MainWindow::resume_session() {
  const QString path = open_file_name(tr("Resume recorded session"), file_dir("session"),
                                      tr("CubeDAgger session (*.cdsession);;All files (*)"));
  if (path.isEmpty()) return;
  if (!confirm_discard(tr("Resuming a recorded session"))) return;
  if (resume_from(path)) store_.setValue("files/session", QFileInfo(path).absolutePath());
}

void MainWindow::replay_session() {
  const QString path = open_file_name(tr("Replay recorded session"), file_dir("session"),
                                      tr("CubeDAgger session (*.cdsession);;All files (*)"));
  if (path.isEmpty()) return;
  if (open_replay(path)) store_.setValue("files/session", QFileInfo(path).absolutePath());
}

bool MainWindow::open_replay(const QString& path) {
#ifdef CUBEDAGGER_UI_HAS_REPLAY
  auto* w = new ReplayWindow(this);
  w->setWindowFlag(Qt::Window);
  w->setAttribute(Qt::WA_DeleteOnClose);
  if (!w->open(path)) {
    show_error(tr("The session cannot be replayed: %1").arg(w->error_text()));
    delete w;
    return false;
  }
  w->show();
  return true;
#else
  (void)path;
  show_error(tr("This build cannot replay sessions (SQLite was not found at build time)"));
  return false;
#endif
}

bool MainWindow::resume_from(const QString& path) {
  SessionSettings s;
  try {
    s = factory_.recorded_settings(path);
  } catch (const std::exception& e) {
    show_error(tr("The session cannot be resumed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  s.teacher = settings_.teacher;
  s.rate_hz = settings_.rate_hz;
  s.episode_steps = settings_.task == s.task ? settings_.episode_steps : 0;
  s.auto_episodes = settings_.auto_episodes;
  s.auto_evaluate_every = settings_.auto_evaluate_every;
  return start_session(s);
}

void MainWindow::toggle_recording(bool on) {
  if (!on) {
    record_to(QString());
    return;
  }
  const QString path = save_file_name(tr("Record the session into"), file_dir("session"),
                                      tr("CubeDAgger session (*.cdsession);;All files (*)"));
  if (path.isEmpty() || !record_to(path)) {
    record_act_->setChecked(!factory_.recording_path().isEmpty());
    return;
  }
  store_.setValue("files/session", QFileInfo(path).absolutePath());
}

bool MainWindow::record_to(const QString& path_in) {
  if (!loop_) {
    show_error(tr("No session: start one before recording it"));
    record_act_->setChecked(false);
    return false;
  }
  const QString path = path_in.isEmpty() ? QString() : with_suffix(path_in, "cdsession");
  try {
    factory_.set_recording(path);
  } catch (const std::exception& e) {
    show_error(tr("Recording could not start: %1").arg(QString::fromStdString(e.what())));
    record_act_->setChecked(!factory_.recording_path().isEmpty());
    return false;
  }
  record_act_->setChecked(!path.isEmpty());
  const auto s = loop_->snapshot();
  const bool in_ep =
      s && (s->phase == session::Phase::kTeaching || s->phase == session::Phase::kPaused ||
            s->phase == session::Phase::kEvaluating);
  if (path.isEmpty()) {
    show_info(in_ep ? tr("Recording stops at the end of this episode") : tr("Recording stopped"));
  } else {
    show_info(
        tr("Recording into %1 from the %2 episode on").arg(path, in_ep ? tr("next") : tr("first")));
  }
  return true;
}

QString MainWindow::with_suffix(const QString& path, const QString& suffix) {
  return QFileInfo(path).suffix().isEmpty() ? path + '.' + suffix : path;
}

void MainWindow::start_episode() {
  if (loop_) loop_->post(session::Command::kStartEpisode);
}

void MainWindow::toggle_pause() {
  if (!loop_) return;
  const auto s = loop_->snapshot();
  loop_->post(s && s->phase == session::Phase::kPaused ? session::Command::kResume
                                                       : session::Command::kPause);
}

void MainWindow::end_episode() {
  if (loop_) loop_->post(session::Command::kEndEpisode);
}

void MainWindow::evaluate() {
  if (!loop_) return;
  // The agent is about to drive the robot with nobody else's hand on it: the operator confirms
  // being there to watch it (unattended runs answer for themselves).
  const int answer = ask_(
      tr("Evaluate the agent alone"),
      tr("The agent drives the robot alone for one episode (nothing enters the dataset). Stay "
         "at the controls: losing the teacher (%1) pauses the run and the robot holds, and Esc "
         "or F12 stops it. Start the agent alone?")
          .arg(settings_.teacher),
      {tr("Start the agent alone"), tr("Cancel")});
  if (answer != 0) return;
  loop_->post(session::Command::kEvaluate);
}

void MainWindow::pause_for_dialog() {
  // A modal dialog shadows the window's shortcuts: the episode pauses (the robot holds) before
  // one opens, and Esc and F12 still latch the stop while it is open (SafetyControls).
  if (!loop_) return;
  const auto s = loop_->snapshot();
  if (s && (s->phase == session::Phase::kTeaching || s->phase == session::Phase::kEvaluating)) {
    loop_->post(session::Command::kPause);
    show_info(tr("Paused while the dialog is open: resume with Ctrl+P"));
  }
}

QString MainWindow::open_file_name(const QString& title, const QString& dir,
                                   const QString& filter) {
  pause_for_dialog();
  // Qt's own dialog (not the desktop's): its keys pass the application's event filters, so the
  // stop's keys reach the stop, and tests can drive it.
  return QFileDialog::getOpenFileName(this, title, dir, filter, nullptr,
                                      QFileDialog::DontUseNativeDialog);
}

QString MainWindow::save_file_name(const QString& title, const QString& dir,
                                   const QString& filter) {
  pause_for_dialog();
  return QFileDialog::getSaveFileName(this, title, dir, filter, nullptr,
                                      QFileDialog::DontUseNativeDialog);
}

void MainWindow::set_protective_stop(bool latched) {
  if (latched) {
    safety_->latch();
  } else {
    safety_->request_release();  // asks for a confirmation
  }
}

QString MainWindow::file_dir(const char* key) const {
  return store_.value(QStringLiteral("files/") + key, QDir::homePath()).toString();
}

void MainWindow::save_policy() {
  const QString path = save_file_name(tr("Save policy"), file_dir("policy"),
                                      tr("CubeDAgger policy (*.cdp);;All files (*)"));
  if (!path.isEmpty() && save_policy_to(path))
    store_.setValue("files/policy", QFileInfo(path).absolutePath());
}

void MainWindow::load_policy() {
  const QString path = open_file_name(tr("Load policy"), file_dir("policy"),
                                      tr("CubeDAgger policy (*.cdp);;All files (*)"));
  if (!path.isEmpty() && load_policy_from(path))
    store_.setValue("files/policy", QFileInfo(path).absolutePath());
}

void MainWindow::save_dataset() {
  const QString path = save_file_name(tr("Save dataset"), file_dir("dataset"),
                                      tr("CubeDAgger dataset (*.cdd);;All files (*)"));
  if (!path.isEmpty() && save_dataset_to(path))
    store_.setValue("files/dataset", QFileInfo(path).absolutePath());
}

void MainWindow::load_dataset() {
  const QString path = open_file_name(tr("Load dataset"), file_dir("dataset"),
                                      tr("CubeDAgger dataset (*.cdd);;All files (*)"));
  if (path.isEmpty() || !loop_) return;
  bool replace = false;
  if (const std::int64_t rows = loop_->engine().dataset().size(); rows > 0) {
    const int answer = ask_(tr("Load dataset"),
                            tr("The session's dataset holds %1 rows. Replace them with the rows "
                               "of %2, or append these to them?")
                                .arg(rows)
                                .arg(QFileInfo(path).fileName()),
                            {tr("Replace"), tr("Append"), tr("Cancel")});
    if (answer < 0 || answer == 2) return;
    replace = answer == 0;
  }
  if (load_dataset_from(path, replace))
    store_.setValue("files/dataset", QFileInfo(path).absolutePath());
}

bool MainWindow::save_policy_to(const QString& path_in) {
  const QString path = with_suffix(path_in, "cdp");
  if (!loop_) {
    show_error(tr("No session: start one before saving its policy"));
    return false;
  }
  try {
    save_policy_file(path.toStdString(), loop_->policy_file());
  } catch (const std::exception& e) {
    show_error(tr("Saving the policy failed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  show_info(tr("Policy saved to %1").arg(path));
  return true;
}

bool MainWindow::load_policy_from(const QString& path) {
  if (!loop_) {
    show_error(tr("No session: start one of the same task before loading a policy"));
    return false;
  }
  PolicyFile file;
  try {
    file = load_policy_file(path.toStdString());
  } catch (const std::exception& e) {
    show_error(tr("Loading the policy failed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  // Made ready here (its copies), installed by the loop between two ticks once no episode runs
  // and no epoch trains: the loop never waits for either.
  std::shared_ptr<Engine::PreparedPolicy> prepared;
  try {
    prepared =
        std::make_shared<Engine::PreparedPolicy>(loop_->engine().prepare_policy(std::move(file)));
  } catch (const std::exception& e) {
    show_error(tr("Loading the policy failed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  loop_->run_when_training_idle(
      [prepared](Engine& e) { e.install_policy(std::move(*prepared)); },
      [this, path](const std::string& error) {
        QMetaObject::invokeMethod(this, [this, path, error] {
          if (error.empty()) {
            show_info(tr("Policy loaded from %1").arg(path));
          } else {
            show_error(tr("Loading the policy failed: %1").arg(QString::fromStdString(error)));
          }
        });
      });
  show_info(tr("Policy %1 will be loaded when no episode runs and no epoch trains").arg(path));
  return true;
}

bool MainWindow::save_dataset_to(const QString& path_in) {
  const QString path = with_suffix(path_in, "cdd");
  if (!loop_) {
    show_error(tr("No session: start one before saving its dataset"));
    return false;
  }
  try {
    session::save_dataset(path.toStdString(), loop_->engine().dataset());
  } catch (const std::exception& e) {
    show_error(tr("Saving the dataset failed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  show_info(tr("Dataset saved to %1").arg(path));
  return true;
}

bool MainWindow::load_dataset_from(const QString& path, bool replace) {
  if (!loop_) {
    show_error(tr("No session: start one of the same task before loading a dataset"));
    return false;
  }
  std::shared_ptr<session::DatasetRows> rows;
  try {
    rows = std::make_shared<session::DatasetRows>(session::load_dataset(
        path.toStdString(), loop_->engine().state_dim(), loop_->engine().action_dim()));
  } catch (const std::exception& e) {
    show_error(tr("Loading the dataset failed: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  const qint64 n = rows->rows;
  const auto done = [this, path, replace, n](const std::string& error) {
    QMetaObject::invokeMethod(this, [this, path, replace, n, error] {
      if (error.empty()) {
        show_info((replace ? tr("Dataset replaced by the %1 rows of %2")
                           : tr("%1 rows of %2 appended to the dataset"))
                      .arg(n)
                      .arg(path));
      } else {
        show_error(tr("Loading the dataset failed: %1").arg(QString::fromStdString(error)));
      }
    });
  };
  if (replace) {
    // The training thread reads the rows while an epoch runs: the new rows are gathered here and
    // swapped in by the loop once no epoch trains (queued, never waited for).
    auto fresh = std::make_shared<Dataset>(rows->state_dim, rows->action_dim);
    try {
      session::append_rows(*rows, *fresh);
    } catch (const std::exception& e) {
      show_error(tr("Loading the dataset failed: %1").arg(QString::fromStdString(e.what())));
      return false;
    }
    loop_->run_when_training_idle([fresh](Engine& e) { e.replace_dataset(*fresh); }, done);
    show_info(tr("Dataset %1 will replace the session's when no episode runs and no epoch trains")
                  .arg(path));
  } else {
    // Appending is safe while an epoch trains (rows never move).
    loop_->run_between_episodes([rows](Engine& e) { session::append_rows(*rows, e.dataset()); },
                                done);
    show_info(tr("Dataset %1 will be appended when no episode runs").arg(path));
  }
  return true;
}

void MainWindow::show_error(const QString& text) {
  banner_->setText(text);
  banner_->show();
  statusBar()->showMessage(text, 10000);
}

void MainWindow::show_info(const QString& text) { statusBar()->showMessage(text, 6000); }

QString MainWindow::error_text() const {
  return banner_->isVisible() || !banner_->isHidden() ? banner_->text() : QString();
}

QString MainWindow::loop_status_text() const { return loop_label_->text(); }
QString MainWindow::phase_text() const { return phase_label_->text(); }

void MainWindow::update_actions(const session::Snapshot* s) {
  const bool have = loop_ != nullptr;
  using session::Phase;
  const Phase ph = s ? s->phase : Phase::kIdle;
  const bool in_ep = ph == Phase::kTeaching || ph == Phase::kPaused || ph == Phase::kEvaluating;
  start_act_->setEnabled(have);
  pause_act_->setEnabled(have && in_ep);
  pause_act_->setText(ph == Phase::kPaused ? tr("Resume") : tr("Pause"));
  end_act_->setEnabled(have && in_ep);
  eval_act_->setEnabled(have);
  safety_->update(s);
  save_policy_act_->setEnabled(have);
  load_policy_act_->setEnabled(have);
  save_data_act_->setEnabled(have);
  load_data_act_->setEnabled(have);
  record_act_->setEnabled(have && factory_.can_record());
  resume_act_->setEnabled(factory_.can_record());
}

void MainWindow::refresh() {
  if (!loop_) return;
  const std::uint64_t version = loop_->snapshot_version();
  if (version == last_version_) return;  // nothing new: skip the frame
  last_version_ = version;
  const auto snap = loop_->snapshot();
  if (!snap) return;
  const session::Snapshot& s = *snap;
  ++frames_;
  show_step(s);
  using session::Phase;
  const bool in_ep =
      s.phase == Phase::kTeaching || s.phase == Phase::kPaused || s.phase == Phase::kEvaluating;
  metrics_->set_episodes(s.episodes);
  // Text panels (device status, status bar) change their numbers every step; set at 4 Hz (and at
  // once when the phase changes) they stay readable and cost a fraction of a relayout per frame.
  const bool texts = !text_clock_.isValid() || text_clock_.elapsed() >= 250 ||
                     s.phase != last_phase_ || s.protective_stop != last_stop_;
  if (texts) {
    text_clock_.restart();
    last_phase_ = s.phase;
    last_stop_ = s.protective_stop;
    devices_->set_snapshot(s);
    metrics_->set_current(in_ep, s.episode, s.episode_score, s.episode_diff,
                          s.phase == Phase::kEvaluating);
  }
  show_camera(s);
  show_scene(s);
  if (s.phase == Phase::kFault) show_error(QString::fromStdString(s.environment_status.message));
  if (texts) show_status(s, in_ep);
  emit snapshot_drawn(s.tick);
}

void MainWindow::show_step(const session::Snapshot& s) {
  // The traces are redrawn when a step was added (a paused or idle loop adds none).
  const bool stepped = history_.add(s);
  if (s.has_record)
    weights_->set_step(s.record.weights, s.record.has_expert, s.record.source, s.protective_stop);
  if (stepped)
    for (auto* strip : strips_) strip->refresh();
}

void MainWindow::show_camera(const session::Snapshot& s) {
  const auto& cam = loop_->camera();
  if (!cam) return;
  // The caption follows the measured rate even while no new frame arrives (a stalled camera
  // shows its falling rate, not the last good one).
  const QString caption =
      tr("frame %1 \u00b7 %2 fps").arg(camera_frame_.index).arg(s.camera_fps, 0, 'f', 1);
  if (cam->latest(camera_frame_)) {
    camera_view_->set_image(
        to_qimage(camera_frame_.image, camera_view_->size(), camera_scaled_),
        tr("frame %1 \u00b7 %2 fps").arg(camera_frame_.index).arg(s.camera_fps, 0, 'f', 1));
  } else if (!s.camera_status.ok()) {
    camera_view_->set_placeholder(QString::fromStdString(s.camera_status.message));
  } else if (camera_view_->has_image()) {
    camera_view_->set_caption(caption);
  }
}

// The scene: the 3-D view renders on its own thread and hands back its newest image.
void MainWindow::show_scene(const session::Snapshot& s) {
  const QImage scene = factory_.render_scene(s, scene_view_->size() * devicePixelRatioF());
  if (!scene.isNull()) {
    QImage shown = scene;
    shown.setDevicePixelRatio(devicePixelRatioF());
    scene_view_->set_image(shown, tr("step %1 / %2").arg(s.episode_step).arg(s.episode_steps));
  } else if (!scene_view_->has_image()) {
    const QString why = factory_.scene_status();
    if (!why.isEmpty() && why != scene_view_->placeholder()) scene_view_->set_placeholder(why);
  } else {
    scene_view_->set_caption(tr("step %1 / %2").arg(s.episode_step).arg(s.episode_steps));
  }
}

QString MainWindow::phase_status(const session::Snapshot& s, bool in_ep) const {
  using session::Phase;
  QString phase;
  switch (s.phase) {
    case Phase::kIdle:
      phase = tr("Idle: start an episode (Ctrl+Enter)");
      break;
    case Phase::kTeaching:
      phase = tr("Teaching");
      break;
    case Phase::kPaused:
      phase = tr("Paused");
      break;
    case Phase::kEvaluating:
      phase = tr("Evaluating the agent alone");
      break;
    case Phase::kFinished:
      phase = tr("Finished");
      break;
    case Phase::kFault:
      phase = tr("FAULT");
      break;
  }
  if (in_ep)
    phase += tr(" \u00b7 episode %1 \u00b7 step %2 / %3")
                 .arg(s.episode)
                 .arg(s.episode_step)
                 .arg(s.episode_steps);
  if (s.protective_stop) phase = tr("<b style='color:#D0212A'>STOPPED</b> \u00b7 ") + phase;
  const QString hold = SafetyControls::hold_text(s);
  if (!hold.isEmpty())
    phase += QStringLiteral(" \u00b7 <span style='color:#D0212A'>") + hold.toHtmlEscaped() +
             QStringLiteral("</span>");
  return phase;
}

// The status bar (phase, loop rate, training), a failed recording, and the actions.
void MainWindow::show_status(const session::Snapshot& s, bool in_ep) {
  phase_label_->setText(phase_status(s, in_ep) + QStringLiteral("  \u2502"));
  const auto& t = s.timing;
  loop_label_->setText(tr("loop %1 Hz \u00b7 p99 jitter %2 ms")
                           .arg(t.rate_hz, 5, 'f', 1)
                           .arg(t.recent_jitter_p99_us / 1000.0, 0, 'f', 2));
  loop_label_->setStyleSheet(
      t.target_hz > 0 && t.rate_hz < 0.97 * t.target_hz && t.ticks > 64 ? "color: #D0212A" : "");
  train_label_->setText(
      s.training.running && s.training.batches_total > 0
          ? tr("training epoch %1: %2 %  \u2502")
                .arg(s.training.epoch + 1)
                .arg(100 * s.training.batches_done / s.training.batches_total)
          : tr("%1 epochs \u00b7 %2 rows  \u2502").arg(s.training.epoch).arg(s.dataset_rows));
  if (s.recording_status.health == devices::Health::kFailed)
    show_error(QString::fromStdString(s.recording_status.message));
  update_actions(&s);
}

void MainWindow::closeEvent(QCloseEvent* e) {
  if (!confirm_discard(tr("Closing the window"))) {
    e->ignore();
    return;
  }
  store_.setValue("window/geometry", saveGeometry());
  settings_.save(store_);
  end_session();
  QMainWindow::closeEvent(e);
}

}  // namespace cubedagger::ui
