#include "cubedagger/ui/session_dialog.hpp"

#include <QComboBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSpinBox>
#include <QVBoxLayout>
#include <algorithm>

#include "cubedagger/devices/robot_profile.hpp"

namespace cubedagger::ui {
namespace {
QDoubleSpinBox* dspin(QWidget* parent, double lo, double hi, int decimals, double step,
                      const char* name) {
  auto* s = new QDoubleSpinBox(parent);
  s->setRange(lo, hi);
  s->setDecimals(decimals);
  s->setSingleStep(step);
  s->setObjectName(name);
  return s;
}
QSpinBox* ispin(QWidget* parent, int lo, int hi, const char* name) {
  auto* s = new QSpinBox(parent);
  s->setRange(lo, hi);
  s->setObjectName(name);
  return s;
}
// What a robot profile file says (its box, speeds, step and home), or why it cannot be used.
QString profile_text(const QString& path) {
  if (path.trimmed().isEmpty()) return {};
  try {
    return QString::fromStdString(
        devices::link::RobotProfile::load(path.trimmed().toStdString()).describe());
  } catch (const std::exception& e) {
    return QString::fromUtf8(e.what());
  }
}

}  // namespace

SessionDialog::SessionDialog(const SessionSettings& initial, const QStringList& tasks,
                             const QStringList& teachers, QWidget* parent)
    : QDialog(parent) {
  setWindowTitle(tr("New teaching session"));
  setObjectName("sessionDialog");
  auto* layout = new QVBoxLayout(this);

  layout->addWidget(session_group(tasks, teachers));
  layout->addWidget(robot_group());
  layout->addWidget(parameters_group());
  layout->addWidget(learning_group());
  error_ = new QLabel(this);
  error_->setObjectName("error");
  error_->setStyleSheet("color: #D0212A");
  error_->setWordWrap(true);
  layout->addWidget(error_);

  auto* buttons = new QDialogButtonBox(
      QDialogButtonBox::Ok | QDialogButtonBox::Cancel | QDialogButtonBox::RestoreDefaults, this);
  buttons->button(QDialogButtonBox::Ok)->setText(tr("Start session"));
  connect(buttons, &QDialogButtonBox::accepted, this, &SessionDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &SessionDialog::reject);
  connect(buttons->button(QDialogButtonBox::RestoreDefaults), &QPushButton::clicked, this,
          &SessionDialog::restore_defaults);
  layout->addWidget(buttons);

  set_settings(initial);
  connect_defaults();
  update_learning_notes();
}

// What is taught, by whom, at which rate.
QGroupBox* SessionDialog::session_group(const QStringList& tasks, const QStringList& teachers) {
  auto* what = new QGroupBox(tr("Session"), this);
  auto* wf = new QFormLayout(what);
  task_ = new QComboBox(what);
  task_->setObjectName("task");
  task_->addItems(tasks);
  method_ = new QComboBox(what);
  method_->setObjectName("method");
  method_->addItems(method_names());
  teacher_ = new QComboBox(what);
  teacher_->setObjectName("teacher");
  teacher_->addItems(teachers);
  rate_ = dspin(what, 0, 2000, 1, 5, "rate");
  rate_->setSuffix(tr(" Hz"));
  rate_->setSpecialValueText(tr("as fast as possible"));
  steps_ = ispin(what, 0, 10000000, "episodeSteps");
  steps_->setSpecialValueText(tr("task default"));
  seed_ = ispin(what, 0, 1000000, "seed");
  wf->addRow(tr("Robot or task"), task_);
  wf->addRow(tr("Method"), method_);
  wf->addRow(tr("Teacher"), teacher_);
  wf->addRow(tr("Control rate"), rate_);
  wf->addRow(tr("Steps per episode"), steps_);
  wf->addRow(tr("Seed"), seed_);

  return what;
}

// The real path of the scooping robot: a robot over the UDP link, a camera through OpenCV and
// the image encoder.
QGroupBox* SessionDialog::robot_group() {
  auto* real = new QGroupBox(tr("Robot and camera (scooping robot)"), this);
  auto* rf = new QFormLayout(real);
  robot_ = new QLineEdit(real);
  robot_->setObjectName("robot");
  robot_->setPlaceholderText(tr("simulated in this program; or HOST:PORT of the robot link"));
  robot_key_ = new QLineEdit(real);
  robot_key_->setObjectName("robotKey");
  robot_key_->setPlaceholderText(
      tr("the link key file both ends read (cubedagger-robot-receiver --make-key FILE)"));
  robot_pose_ = new QComboBox(real);
  robot_pose_->setObjectName("robotPose");
  robot_pose_->addItem(tr("commanded: the target sent last"), QStringLiteral("commanded"));
  robot_pose_->addItem(tr("measured: the pose the robot reports"), QStringLiteral("measured"));
  robot_profile_ = new QLineEdit(real);
  robot_profile_->setObjectName("robotProfile");
  robot_profile_->setPlaceholderText(
      tr("the simulated robot's bounds; or the robot's profile file"));
  robot_profile_text_ = new QLabel(real);
  robot_profile_text_->setObjectName("robotProfileText");
  robot_profile_text_->setWordWrap(true);
  connect(robot_profile_, &QLineEdit::textChanged, this,
          [this](const QString& path) { robot_profile_text_->setText(profile_text(path)); });
  camera_ = new QLineEdit(real);
  camera_->setObjectName("camera");
  camera_->setPlaceholderText(tr("the robot's simulated camera; or 0, /dev/video0, a file, a URL"));
  encoder_ = new QLineEdit(real);
  encoder_->setObjectName("encoder");
  encoder_->setPlaceholderText(tr("builtin, builtin-spatial, or the path of an ONNX file"));
  auto* browse = new QPushButton(tr("ONNX file..."), real);
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getOpenFileName(this, tr("Image encoder"), QString(),
                                                      tr("ONNX model (*.onnx);;All files (*)"),
                                                      nullptr, QFileDialog::DontUseNativeDialog);
    if (!path.isEmpty()) encoder_->setText(path);
  });
  auto* enc_row = new QHBoxLayout;
  enc_row->addWidget(encoder_, 1);
  enc_row->addWidget(browse);
  rf->addRow(tr("Robot (UDP link)"), robot_);
  rf->addRow(tr("Robot key"), robot_key_);
  rf->addRow(tr("Pose in the state"), robot_pose_);
  rf->addRow(tr("Robot profile"), robot_profile_);
  rf->addRow(QString(), robot_profile_text_);
  rf->addRow(tr("Camera"), camera_);
  rf->addRow(tr("Image encoder"), enc_row);
  frame_age_ = dspin(real, 0, 60000, 0, 10, "frameAgeBound");
  frame_age_->setSuffix(tr(" ms"));
  frame_age_->setSpecialValueText(tr("automatic"));
  frame_age_->setToolTip(
      tr("A state is never built from a camera frame older than this: the robot holds with "
         "\"camera frame late\". Automatic: twice the larger of the frame interval and the "
         "encoder's time, plus twice the encoder's time, measured on the first 30 frames (the "
         "device panel shows the value in use)"));
  rf->addRow(tr("Camera frame age bound"), frame_age_);
  record_frames_ = ispin(real, 0, 1000000, "recordFrames");
  record_frames_->setSpecialValueText(tr("none"));
  record_frames_->setToolTip(
      tr("A recorded session keeps the camera's frame every this many "
         "steps (160 px JPEG, for File > Replay session)"));
  rf->addRow(tr("Keep a frame every N steps"), record_frames_);

  return real;
}

// The method's parameters.
QGroupBox* SessionDialog::parameters_group() {
  auto* params = new QGroupBox(tr("Parameters (the paper's defaults unless marked)"), this);
  auto* pf = new QFormLayout(params);
  heads_ = ispin(params, 1, 64, "heads");
  hidden_ = new QLineEdit(params);
  hidden_->setObjectName("hidden");
  lr_ = dspin(params, 1e-7, 1, 6, 1e-4, "learningRate");
  delta_ = dspin(params, 0, 10, 3, 0.05, "deltaBar");
  sigma_ = dspin(params, 1e-6, 10, 3, 0.05, "sigmaBar");
  noise_t_ = dspin(params, 0, 1000, 2, 0.5, "noiseT");
  noise_t_->setSuffix(tr(" s"));
  eps_ = dspin(params, 1e-9, 0.1, 6, 1e-4, "eps");
  itp_ = ispin(params, 1, 64, "itpBudget");
  batch_ = ispin(params, 1, 100000, "batch");
  pf->addRow(tr("Ensemble size K"), heads_);
  pf->addRow(tr("Hidden layers"), hidden_);
  pf->addRow(tr("Learning rate (AdaTerm)"), lr_);
  pf->addRow(tr("Switching threshold \u0394\u0304"), delta_);
  sigma_note_ = new QLabel(params);
  sigma_note_->setObjectName("sigmaBarNote");
  sigma_->setToolTip(
      tr("sigma_bar, in units of the action. The paper's 0.1 was set for target-pose actions; "
         "with rate actions it is a tenth of one period's travel, and CubeDAgger (C3) on the "
         "scooping robot defaults to 1 (a departure). Measured headless on the privileged state "
         "(docs/learning.md, fourth pass): C3's agent alone scooped all three balls in 0 of 15 "
         "final tests at 0.1 and in 10 of 15 at 1."));
  auto* sigma_row = new QHBoxLayout;
  sigma_row->addWidget(sigma_, 1);
  sigma_row->addWidget(sigma_note_);
  pf->addRow(tr("Uncertainty threshold \u03c3\u0304"), sigma_row);
  pf->addRow(tr("Red-noise time constant T"), noise_t_);
  pf->addRow(tr("Constraint \u03b5"), eps_);
  pf->addRow(tr("ITP iterations"), itp_);
  pf->addRow(tr("Batch size B"), batch_);

  return params;
}

// Where the studio's scooping robot departs from the paper: each row says which its value is,
// its tooltip what was measured (docs/learning.md, "Rung (a), third pass").
QGroupBox* SessionDialog::learning_group() {
  auto* learning = new QGroupBox(tr("Learning (each marked: the paper's or a departure)"), this);
  learning->setObjectName("learningSettings");
  auto* lf = new QFormLayout(learning);
  action_ = new QComboBox(learning);
  action_->setObjectName("action");
  action_->addItem(tr("target pose (the paper's)"), QStringLiteral("target"));
  action_->addItem(tr("rate of the target, as a SpaceMouse drives it"), QStringLiteral("rate"));
  action_->setToolTip(
      tr("What the scooping robot's action is. Target pose: the paper's. Rate: -1..1 per "
         "dimension moves the target by up to the speed limits in one period, 0 holds it (a "
         "departure, the studio's default on the scooping robot). Measured headless "
         "(docs/learning.md, third pass): with the target pose the agent copies the target in "
         "its state and stands still; with rate actions, beta-NLL 1 and 10 passes, "
         "EnsembleDAgger's agent (EV1) alone scooped all three balls in 14 of 15 final tests on "
         "the privileged state, and 25 balls in 15 tests (2 with all three) on the camera's "
         "visual state; CubeDAgger (C3) scored 0 on the privileged state."));
  nll_beta_ = dspin(learning, 0, 1, 2, 0.25, "nllBeta");
  nll_beta_->setToolTip(
      tr("0: the paper's Gaussian NLL. Above 0: beta-NLL, each row's loss weighed by its "
         "predicted variance to the power beta, so that the heads cannot leave the rows they do "
         "not fit by raising their scale (a departure; 1 is the studio's default on the "
         "scooping robot). Measured with rate actions (behaviour cloning, 10 episodes): the "
         "fit error on the rows where the teacher moves 0.13 instead of 0.22."));
  epochs_ = ispin(learning, 1, 1000, "epochsPerEpisode");
  epochs_->setToolTip(
      tr("Passes over the dataset after each episode. 1: the paper's. 10 (a departure, the "
         "studio's default on the scooping robot): with rate actions the fit error on the rows "
         "where the teacher moves 0.12 instead of 0.22 after 10 episodes, 0.07 together with "
         "beta-NLL 1. Each pass costs training time between episodes."));
  auto note = [learning](const char* name) {
    auto* l = new QLabel(learning);
    l->setObjectName(name);
    l->setMinimumWidth(150);
    return l;
  };
  action_note_ = note("actionNote");
  nll_beta_note_ = note("nllBetaNote");
  epochs_note_ = note("epochsNote");
  auto row = [&](const QString& label, QWidget* field, QLabel* n) {
    auto* h = new QHBoxLayout;
    h->addWidget(field, 1);
    h->addWidget(n);
    lf->addRow(label, h);
  };
  row(tr("Action space (scooping robot)"), action_, action_note_);
  row(tr("\u03b2 of the \u03b2-NLL"), nll_beta_, nll_beta_note_);
  row(tr("Passes per episode"), epochs_, epochs_note_);

  return learning;
}

// The task's defaults on a change of task, sigma_bar's default on a change of action space, and
// the learning notes on every change of a learning setting.
void SessionDialog::connect_defaults() {
  connect(method_, &QComboBox::currentTextChanged, this, &SessionDialog::method_changed);
  connect(task_, &QComboBox::currentTextChanged, this, [this] {
    SessionSettings s = settings();
    s.apply_task_defaults();
    hidden_->setText(s.hidden);
    lr_->setValue(s.learning_rate);
    itp_->setValue(s.itp_budget);
    action_->blockSignals(true);
    action_->setCurrentIndex(action_->findData(s.action));
    action_->blockSignals(false);
    nll_beta_->setValue(s.nll_beta);
    epochs_->setValue(s.epochs_per_episode);
    sigma_->setValue(s.sigma_bar);
    update_learning_notes();
  });
  // The action space changes sigma_bar's default (its unit is the action's).
  connect(action_, &QComboBox::currentIndexChanged, this, [this] {
    try {
      sigma_->setValue(settings().default_sigma_bar());
    } catch (const std::exception&) {
    }
    update_learning_notes();
  });
  connect(sigma_, &QDoubleSpinBox::valueChanged, this, &SessionDialog::update_learning_notes);
  connect(nll_beta_, &QDoubleSpinBox::valueChanged, this, &SessionDialog::update_learning_notes);
  connect(epochs_, &QSpinBox::valueChanged, this, &SessionDialog::update_learning_notes);
}

void SessionDialog::update_learning_notes() {
  const SessionSettings s = settings();
  const auto mark = [](QLabel* l, bool papers) {
    l->setText(papers ? tr("the paper's") : tr("departure (docs/learning.md)"));
    l->setStyleSheet(papers ? QString() : QStringLiteral("color: #B25E00"));
  };
  const bool scoop = s.task == QStringLiteral("scoop");
  action_->setEnabled(scoop);
  mark(action_note_, s.action_is_papers());
  if (!scoop) action_note_->setText(tr("(scooping robot only)"));
  mark(nll_beta_note_, s.nll_beta_is_papers());
  mark(epochs_note_, s.epochs_are_papers());
  mark(sigma_note_, s.sigma_bar_is_papers());
}

void SessionDialog::set_settings(const SessionSettings& s) {
  task_->setCurrentText(s.task);
  method_->blockSignals(true);
  method_->setCurrentText(s.method);
  method_->blockSignals(false);
  teacher_->setCurrentText(s.teacher);
  rate_->setValue(s.rate_hz);
  steps_->setValue(s.episode_steps);
  seed_->setValue(s.seed);
  robot_->setText(s.robot);
  robot_key_->setText(s.robot_key);
  robot_pose_->setCurrentIndex(std::max(0, robot_pose_->findData(s.robot_pose)));
  robot_profile_->setText(s.robot_profile);
  robot_profile_text_->setText(profile_text(s.robot_profile));
  camera_->setText(s.camera);
  encoder_->setText(s.encoder);
  frame_age_->setValue(s.frame_age_bound_ms);
  record_frames_->setValue(s.record_frames);
  heads_->setValue(s.heads);
  hidden_->setText(s.hidden);
  lr_->setValue(s.learning_rate);
  delta_->setValue(s.delta_bar);
  sigma_->setValue(s.sigma_bar);
  noise_t_->setValue(s.noise_time_constant_s);
  eps_->setValue(s.eps);
  itp_->setValue(s.itp_budget);
  batch_->setValue(s.batch_size);
  action_->blockSignals(true);  // its own sigma_bar comes with the settings
  action_->setCurrentIndex(std::max(0, action_->findData(s.action)));
  action_->blockSignals(false);
  nll_beta_->setValue(s.nll_beta);
  epochs_->setValue(s.epochs_per_episode);
  update_learning_notes();
}

SessionSettings SessionDialog::settings() const {
  SessionSettings s;
  s.task = task_->currentText();
  s.method = method_->currentText();
  s.teacher = teacher_->currentText();
  s.rate_hz = rate_->value();
  s.episode_steps = steps_->value();
  s.seed = seed_->value();
  s.robot = robot_->text().trimmed();
  s.robot_key = robot_key_->text().trimmed();
  s.robot_pose = robot_pose_->currentData().toString();
  s.robot_profile = robot_profile_->text().trimmed();
  s.camera = camera_->text().trimmed();
  s.encoder =
      encoder_->text().trimmed().isEmpty() ? QStringLiteral("builtin") : encoder_->text().trimmed();
  s.frame_age_bound_ms = frame_age_->value();
  s.record_frames = record_frames_->value();
  s.heads = heads_->value();
  s.hidden = hidden_->text();
  s.learning_rate = lr_->value();
  s.delta_bar = delta_->value();
  s.sigma_bar = sigma_->value();
  s.noise_time_constant_s = noise_t_->value();
  s.eps = eps_->value();
  s.itp_budget = itp_->value();
  s.batch_size = batch_->value();
  s.action = action_->currentData().toString();
  s.nll_beta = nll_beta_->value();
  s.epochs_per_episode = epochs_->value();
  return s;
}

void SessionDialog::method_changed() {
  SessionSettings s = settings();
  try {
    s.apply_method_defaults();
  } catch (const std::exception&) {
    return;
  }
  delta_->setValue(s.delta_bar);
  sigma_->setValue(s.sigma_bar);
  noise_t_->setValue(s.noise_time_constant_s);
}

void SessionDialog::restore_defaults() {
  SessionSettings d;
  d.task = task_->currentText();
  d.teacher = teacher_->currentText();
  d.method = method_->currentText();
  try {
    d.apply_method_defaults();
  } catch (const std::exception&) {
  }
  d.apply_task_defaults();
  set_settings(d);
}

void SessionDialog::accept() {
  try {
    settings().validate();
  } catch (const std::exception& e) {
    error_->setText(QString::fromStdString(e.what()));
    return;
  }
  QDialog::accept();
}

}  // namespace cubedagger::ui
