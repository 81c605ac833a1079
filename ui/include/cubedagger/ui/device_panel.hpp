#pragma once
// Device status: the teaching input with its six axes and buttons live, the camera's frame rate,
// the control loop's rate and jitter, and the training progress of the current epoch with its
// loss. A device fault shows here as a coloured status and a message, never as an error dialog.

#include <QLabel>
#include <QProgressBar>
#include <QWidget>

#include "cubedagger/session/teaching_loop.hpp"

namespace cubedagger::ui {

/// Six axes as centred bars and up to eight buttons as lamps.
class AxesView : public QWidget {
  Q_OBJECT
 public:
  explicit AxesView(QWidget* parent = nullptr);
  void set_state(const devices::InputState& s, bool present);
  QSize sizeHint() const override { return {260, 92}; }

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  devices::InputState state_;
  bool present_ = false;
};

class DevicePanel : public QWidget {
  Q_OBJECT
 public:
  explicit DevicePanel(QWidget* parent = nullptr);
  void set_snapshot(const session::Snapshot& s);

  QString input_status_text() const { return input_status_->text(); }
  QString environment_status_text() const { return env_status_->text(); }
  int training_percent() const { return training_->value(); }

 private:
  QLabel* input_name_;
  QLabel* input_status_;
  AxesView* axes_;
  QLabel* camera_status_;
  QLabel* recording_status_;
  QLabel* loop_rate_;
  QLabel* loop_jitter_;
  QLabel* loop_training_jitter_;
  QLabel* env_status_;
  QProgressBar* training_;
  QLabel* training_text_;
};

/// "<dot> OK: message" with the dot in the health colour (rich text for a QLabel).
QString status_html(const devices::DeviceStatus& s);

}  // namespace cubedagger::ui
