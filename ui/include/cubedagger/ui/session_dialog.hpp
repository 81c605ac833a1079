#pragma once
// "New session": robot or simulated task, method (EV1/EV2/C1/C2/C3 or a baseline), teacher, the
// paper's parameters with their defaults, and the learning settings (action space, beta-NLL,
// passes per episode), each marked as the paper's or a departure.

#include <QDialog>
#include <QStringList>

#include "cubedagger/ui/session_settings.hpp"

class QComboBox;
class QDoubleSpinBox;
class QLineEdit;
class QSpinBox;
class QLabel;
class QGroupBox;

namespace cubedagger::ui {

class SessionDialog : public QDialog {
  Q_OBJECT
 public:
  /// `tasks` and `teachers` list what the program can build (name, shown label).
  SessionDialog(const SessionSettings& initial, const QStringList& tasks,
                const QStringList& teachers, QWidget* parent = nullptr);
  SessionSettings settings() const;
  void set_settings(const SessionSettings& s);

 public slots:
  void accept() override;
  void restore_defaults();

 private slots:
  void method_changed();
  void update_learning_notes();

 private:
  // The constructor's steps: its four groups of fields, and the connections that keep defaults.
  QGroupBox* session_group(const QStringList& tasks, const QStringList& teachers);
  QGroupBox* robot_group();
  QGroupBox* parameters_group();
  QGroupBox* learning_group();
  void connect_defaults();
  QComboBox *task_, *method_, *teacher_, *action_;
  QSpinBox *heads_, *itp_, *batch_, *seed_, *steps_, *epochs_;
  QLineEdit *hidden_, *robot_, *robot_key_, *camera_, *encoder_;
  QComboBox* robot_pose_;
  QLineEdit* robot_profile_;
  QLabel* robot_profile_text_;  // what the profile file says, or why it cannot be used
  QDoubleSpinBox *lr_, *delta_, *sigma_, *noise_t_, *eps_, *rate_, *nll_beta_;
  QDoubleSpinBox* frame_age_ = nullptr;  // ms, 0: automatic
  QSpinBox* record_frames_ = nullptr;    // steps, 0: no frames kept
  QLabel *action_note_, *nll_beta_note_, *epochs_note_, *sigma_note_;
  QLabel* error_;
};

}  // namespace cubedagger::ui
