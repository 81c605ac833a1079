#pragma once
// The protective stop and its release. Esc, F12 or the red button latch the stop; pressing them
// again changes nothing. Only the labelled action "Release protective stop..." releases it, and
// only after a confirmation whose default answer keeps the stop.

#include <QObject>
#include <QString>
#include <functional>

class QAction;
class QWidget;

namespace cubedagger::session {
class TeachingLoop;
struct Snapshot;
}  // namespace cubedagger::session

namespace cubedagger::ui {

class SafetyControls : public QObject {
  Q_OBJECT
 public:
  explicit SafetyControls(QWidget* window);
  QAction* stop_action() const { return stop_; }
  QAction* release_action() const { return release_; }
  void set_loop(session::TeachingLoop* loop);
  /// Mirror the loop's latch: the stop shows checked and the release is enabled while latched.
  void update(const session::Snapshot* s);
  /// Asks the operator to confirm a release (default: a dialog whose default button keeps the
  /// stop). Tests replace it.
  std::function<bool(QWidget* parent)> confirm;
  /// Why the robot holds this tick, with the hold counters, for the status bar ("" if it
  /// does not hold and never held).
  static QString hold_text(const session::Snapshot& s);

 public slots:
  void latch();
  /// Release after confirmation; returns true if released.
  bool request_release();

 private:
  QWidget* window_;
  session::TeachingLoop* loop_ = nullptr;
  QAction* stop_;
  QAction* release_;
};

}  // namespace cubedagger::ui
