#pragma once
// "New session": robot or simulated task, method (EV1/EV2/C1/C2/C3 or a baseline), teacher, and
// the paper's parameters with their defaults.

#include <QDialog>
#include <QStringList>

#include "cubedagger/ui/session_settings.hpp"

class QComboBox;
class QDoubleSpinBox;
class QLineEdit;
class QSpinBox;
class QLabel;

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

 private:
  QComboBox *task_, *method_, *teacher_;
  QSpinBox *heads_, *itp_, *batch_, *seed_, *steps_;
  QLineEdit *hidden_, *robot_, *camera_, *encoder_;
  QDoubleSpinBox *lr_, *delta_, *sigma_, *noise_t_, *eps_, *rate_;
  QLabel* error_;
};

}  // namespace cubedagger::ui
