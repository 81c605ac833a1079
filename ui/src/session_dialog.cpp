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
}  // namespace

SessionDialog::SessionDialog(const SessionSettings& initial, const QStringList& tasks,
                             const QStringList& teachers, QWidget* parent)
    : QDialog(parent) {
  setWindowTitle(tr("New teaching session"));
  setObjectName("sessionDialog");
  auto* layout = new QVBoxLayout(this);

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
  layout->addWidget(what);

  // The real path of the scooping robot: a robot over the UDP link, a camera through OpenCV and
  // the image encoder.
  auto* real = new QGroupBox(tr("Robot and camera (scooping robot)"), this);
  auto* rf = new QFormLayout(real);
  robot_ = new QLineEdit(real);
  robot_->setObjectName("robot");
  robot_->setPlaceholderText(tr("simulated in this program; or HOST:PORT of the robot link"));
  camera_ = new QLineEdit(real);
  camera_->setObjectName("camera");
  camera_->setPlaceholderText(tr("the robot's simulated camera; or 0, /dev/video0, a file, a URL"));
  encoder_ = new QLineEdit(real);
  encoder_->setObjectName("encoder");
  encoder_->setPlaceholderText(tr("builtin, or the path of an ONNX file"));
  auto* browse = new QPushButton(tr("ONNX file..."), real);
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getOpenFileName(this, tr("Image encoder"), QString(),
                                                      tr("ONNX model (*.onnx);;All files (*)"));
    if (!path.isEmpty()) encoder_->setText(path);
  });
  auto* enc_row = new QHBoxLayout;
  enc_row->addWidget(encoder_, 1);
  enc_row->addWidget(browse);
  rf->addRow(tr("Robot (UDP link)"), robot_);
  rf->addRow(tr("Camera"), camera_);
  rf->addRow(tr("Image encoder"), enc_row);
  layout->addWidget(real);

  auto* params = new QGroupBox(tr("Parameters (paper defaults)"), this);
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
  pf->addRow(tr("Uncertainty threshold \u03c3\u0304"), sigma_);
  pf->addRow(tr("Red-noise time constant T"), noise_t_);
  pf->addRow(tr("Constraint \u03b5"), eps_);
  pf->addRow(tr("ITP iterations"), itp_);
  pf->addRow(tr("Batch size B"), batch_);
  layout->addWidget(params);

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
  connect(method_, &QComboBox::currentTextChanged, this, &SessionDialog::method_changed);
  connect(task_, &QComboBox::currentTextChanged, this, [this] {
    SessionSettings s = settings();
    s.apply_task_defaults();
    hidden_->setText(s.hidden);
    lr_->setValue(s.learning_rate);
    itp_->setValue(s.itp_budget);
  });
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
  camera_->setText(s.camera);
  encoder_->setText(s.encoder);
  heads_->setValue(s.heads);
  hidden_->setText(s.hidden);
  lr_->setValue(s.learning_rate);
  delta_->setValue(s.delta_bar);
  sigma_->setValue(s.sigma_bar);
  noise_t_->setValue(s.noise_time_constant_s);
  eps_->setValue(s.eps);
  itp_->setValue(s.itp_budget);
  batch_->setValue(s.batch_size);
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
  s.camera = camera_->text().trimmed();
  s.encoder =
      encoder_->text().trimmed().isEmpty() ? QStringLiteral("builtin") : encoder_->text().trimmed();
  s.heads = heads_->value();
  s.hidden = hidden_->text();
  s.learning_rate = lr_->value();
  s.delta_bar = delta_->value();
  s.sigma_bar = sigma_->value();
  s.noise_time_constant_s = noise_t_->value();
  s.eps = eps_->value();
  s.itp_budget = itp_->value();
  s.batch_size = batch_->value();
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
