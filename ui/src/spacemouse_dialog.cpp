#include "cubedagger/ui/spacemouse_dialog.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>
#include <stdexcept>

#include "cubedagger/ui/device_panel.hpp"

namespace cubedagger::ui {
namespace {

const char* const kAxes[6] = {"x", "y", "z", "rx", "ry", "rz"};

QDoubleSpinBox* spin(QWidget* parent, double lo, double hi, double step, int decimals,
                     const QString& name) {
  auto* s = new QDoubleSpinBox(parent);
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(decimals);
  s->setObjectName(name);
  return s;
}

}  // namespace

SpaceMouseDialog::SpaceMouseDialog(QString path, std::function<RawSpaceMouseInput()> source,
                                   QWidget* parent)
    : QDialog(parent), path_(std::move(path)), source_(std::move(source)) {
  setObjectName("spaceMouseDialog");
  setWindowTitle(tr("SpaceMouse settings"));
  auto* layout = new QVBoxLayout(this);
  auto* file = new QLabel(
      tr("Settings file: <b>%1</b><br>read by the <i>spacemouse</i> teacher when a session "
         "starts and by cubedagger-spacemouse-monitor")
          .arg(path_.toHtmlEscaped()),
      this);
  file->setObjectName("settingsFile");
  file->setWordWrap(true);
  layout->addWidget(file);
  layout->addWidget(axes_group());
  layout->addWidget(device_group());
  layout->addWidget(preview_group());
  message_ = new QLabel(this);
  message_->setObjectName("settingsMessage");
  message_->setWordWrap(true);
  layout->addWidget(message_);
  layout->addWidget(button_box());
  read_file();

  timer_.setInterval(33);
  connect(&timer_, &QTimer::timeout, this, &SpaceMouseDialog::refresh_preview);
  if (source_) {
    timer_.start();
  } else {
    status_->setText(tr("No preview: no SpaceMouse can be opened in this build"));
  }
  refresh_preview();
}

// One row per output axis: the device axis it reads, its sign, scale and rate speed.
QGroupBox* SpaceMouseDialog::axes_group() {
  auto* axes_box = new QGroupBox(tr("Axes (output axis i drives action dimension i)"), this);
  auto* grid = new QGridLayout(axes_box);
  const QStringList head = {tr("output"), tr("reads device axis"), tr("invert"), tr("scale"),
                            tr("rate speed (units/s)")};
  for (int c = 0; c < head.size(); ++c) grid->addWidget(new QLabel(head[c], axes_box), 0, c);
  for (int i = 0; i < 6; ++i) {
    const auto k = std::size_t(i);
    const QString n = QString::fromLatin1(kAxes[i]);
    grid->addWidget(new QLabel(QStringLiteral("<b>%1</b>").arg(n), axes_box), i + 1, 0);
    axis_[k] = new QComboBox(axes_box);
    axis_[k]->setObjectName("axis_" + n);
    for (const char* a : kAxes) axis_[k]->addItem(QString::fromLatin1(a));
    grid->addWidget(axis_[k], i + 1, 1);
    invert_[k] = new QCheckBox(axes_box);
    invert_[k]->setObjectName("invert_" + n);
    grid->addWidget(invert_[k], i + 1, 2);
    scale_[k] = spin(axes_box, 0.01, 100, 0.1, 2, "scale_" + n);
    grid->addWidget(scale_[k], i + 1, 3);
    speed_[k] = spin(axes_box, 0.01, 10, 0.05, 2, "speed_" + n);
    speed_[k]->setToolTip(
        tr("On a robot whose action is a pose target: how fast full deflection moves the target "
           "(the range [-1, 1] is 2 units wide)"));
    grid->addWidget(speed_[k], i + 1, 4);
  }
  return axes_box;
}

// Full scale, dead zone and the deadman button.
QGroupBox* SpaceMouseDialog::device_group() {
  auto* general = new QGroupBox(tr("Device"), this);
  auto* form = new QFormLayout(general);
  full_scale_ = spin(general, 1, 10000, 10, 0, "fullScale");
  full_scale_->setToolTip(
      tr("Raw counts that read as full deflection (a SpaceNavigator reaches "
         "about 350)"));
  form->addRow(tr("Full scale (counts)"), full_scale_);
  dead_zone_ = spin(general, 0, 0.95, 0.01, 2, "deadZone");
  dead_zone_->setToolTip(tr("Fraction of full scale around zero that reads as zero"));
  form->addRow(tr("Dead zone"), dead_zone_);
  deadman_ = new QComboBox(general);
  deadman_->setObjectName("deadmanButton");
  deadman_->addItem(tr("none"));
  for (int b = 0; b < 8; ++b) deadman_->addItem(tr("button %1").arg(b));
  deadman_->setToolTip(
      tr("A button that must be held to teach: released, the teacher is lost and the episode "
         "pauses with the robot holding. Button 0 is HG-DAgger's takeover"));
  form->addRow(tr("Deadman"), deadman_);
  return general;
}

// What a teacher would read with the settings as the fields say: status, axes and raw counts.
QGroupBox* SpaceMouseDialog::preview_group() {
  auto* preview = new QGroupBox(tr("Live preview (as these settings shape the puck)"), this);
  auto* pl = new QVBoxLayout(preview);
  status_ = new QLabel(preview);
  status_->setObjectName("previewStatus");
  status_->setWordWrap(true);
  status_->setTextFormat(Qt::RichText);
  axes_ = new ui::AxesView(preview);
  axes_->setMinimumHeight(110);
  raw_ = new QLabel(preview);
  raw_->setObjectName("rawCounts");
  pl->addWidget(status_);
  pl->addWidget(axes_);
  pl->addWidget(raw_);
  return preview;
}

// Save (checks and writes the file, then closes), Defaults and Close.
QDialogButtonBox* SpaceMouseDialog::button_box() {
  auto* buttons = new QDialogButtonBox(this);
  auto* save_button = buttons->addButton(tr("Save"), QDialogButtonBox::AcceptRole);
  save_button->setObjectName("saveButton");
  auto* defaults = buttons->addButton(tr("Defaults"), QDialogButtonBox::ResetRole);
  defaults->setObjectName("defaultsButton");
  auto* close = buttons->addButton(QDialogButtonBox::Close);
  close->setObjectName("closeButton");
  connect(save_button, &QPushButton::clicked, this, [this] {
    QString error;
    if (save(&error)) accept();
  });
  connect(defaults, &QPushButton::clicked, this,
          [this] { set_config(devices::SpaceMouseConfig{}); });
  connect(close, &QPushButton::clicked, this, &QDialog::reject);
  return buttons;
}

// The settings file into the fields: its defaults, and a message, when it cannot be used.
void SpaceMouseDialog::read_file() {
  std::string error;
  set_config(devices::load_spacemouse_config_or_defaults(path_.toStdString(), &error));
  if (!error.empty())
    message_->setText(tr("The file could not be used, these are the defaults (Save replaces "
                         "it): %1")
                          .arg(QString::fromStdString(error)));
}

devices::SpaceMouseConfig SpaceMouseDialog::config() const {
  devices::SpaceMouseConfig c;
  for (std::size_t i = 0; i < 6; ++i) {
    c.axis_map[i] = axis_[i]->currentIndex();
    c.sign[i] = invert_[i]->isChecked() ? -1.0 : 1.0;
    c.scale[i] = scale_[i]->value();
    c.speed[i] = speed_[i]->value();
  }
  c.full_scale = full_scale_->value();
  c.dead_zone = dead_zone_->value();
  c.deadman_button = deadman_->currentIndex() - 1;
  return c;
}

void SpaceMouseDialog::set_config(const devices::SpaceMouseConfig& c) {
  for (std::size_t i = 0; i < 6; ++i) {
    axis_[i]->setCurrentIndex(c.axis_map[i]);
    invert_[i]->setChecked(c.sign[i] < 0);
    scale_[i]->setValue(c.scale[i]);
    speed_[i]->setValue(c.speed[i]);
  }
  full_scale_->setValue(c.full_scale);
  dead_zone_->setValue(c.dead_zone);
  deadman_->setCurrentIndex(c.deadman_button + 1);
}

bool SpaceMouseDialog::save(QString* error) {
  const devices::SpaceMouseConfig c = config();
  try {
    c.validate();
    c.save(path_.toStdString());
  } catch (const std::exception& e) {
    const QString why = QString::fromStdString(e.what());
    message_->setText(tr("Not saved: %1").arg(why));
    if (error) *error = why;
    return false;
  }
  message_->setText(tr("Saved to %1; the next SpaceMouse session uses it").arg(path_));
  emit saved(c);
  return true;
}

void SpaceMouseDialog::refresh_preview() {
  if (!source_) return;
  const RawSpaceMouseInput in = source_();
  const devices::SpaceMouseConfig c = config();
  devices::InputState s;
  s.connected = in.connected;
  s.buttons = in.buttons;
  s.deadman_ok = c.deadman_button < 0 || ((in.buttons >> c.deadman_button) & 1u);
  // The duplicate-axis check of validate() is the only one the fields allow to fail.
  bool valid = true;
  try {
    c.validate();
  } catch (const std::exception& e) {
    valid = false;
    message_->setText(tr("Not valid yet: %1").arg(QString::fromStdString(e.what())));
  }
  if (valid && message_->text().startsWith(tr("Not valid yet"))) message_->clear();
  if (valid && in.connected && s.deadman_ok) s.axes = devices::shape_spacemouse_axes(c, in.raw);
  preview_ = s;
  axes_->set_state(s, true);
  QString state = ui::status_html(in.status);
  if (in.connected && !s.deadman_ok)
    state += tr(" &middot; <b>deadman released</b>: the teacher would be lost");
  status_->setText(state);
  raw_->setText(tr("raw counts: %1 %2 %3 %4 %5 %6")
                    .arg(in.raw[0])
                    .arg(in.raw[1])
                    .arg(in.raw[2])
                    .arg(in.raw[3])
                    .arg(in.raw[4])
                    .arg(in.raw[5]));
}

}  // namespace cubedagger::ui
