// The protective stop is always reachable: with each of the window's dialogs open during an
// episode, Esc and F12 are pressed as key events on the dialog's focused widget, and the robot
// must hold under the latched stop. Before a dialog opens the episode pauses (the robot holds);
// an agent-alone run asks for a confirmation first.

#include <QAction>
#include <QApplication>
#include <QDialog>
#include <QFileDialog>
#include <QMessageBox>
#include <QTimer>
#include <QtTest>
#include <functional>

#include "cubedagger/record/session_store.hpp"
#include "cubedagger/ui/main_window.hpp"
#include "session_recording.hpp"
#include "studio_window_test.hpp"
#include "test_support.hpp"

using namespace cubedagger;

class StopReachableTest : public test::StudioWindowTest {
  Q_OBJECT
 private:
  struct Pressed {
    QString dialog;         ///< class of the modal dialog that was open
    bool paused = false;    ///< the episode was paused when it opened
    bool esc_held = false;  ///< Esc latched the stop and the robot held
    bool f12_held = false;
    bool still_open =
        false;  ///< the dialog was still open after the keys (the keys were the stop's)
  };

  // Waits (inside the dialog's own event loop) for `pred` on the loop's snapshots.
  bool wait_snapshot(const std::function<bool(const session::Snapshot&)>& pred, int ms = 5000) {
    QElapsedTimer clock;
    clock.start();
    while (clock.elapsed() < ms) {
      const auto s = snap();
      if (s && pred(*s)) return true;
      QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
    }
    return false;
  }

  // The modal dialog once one is open, the events processed meanwhile; null after 10 s without.
  static QWidget* open_modal() {
    QElapsedTimer clock;
    clock.start();
    QWidget* modal = nullptr;
    while (!(modal = QApplication::activeModalWidget()) && clock.elapsed() < 10000)
      QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
    return modal;
  }

  // Presses Esc, then (after a release) F12 on the open modal dialog, then closes it.
  void press_keys_in_dialog(Pressed& out) {
    QWidget* const modal = open_modal();
    if (!modal) return;
    out.dialog = QString::fromLatin1(modal->metaObject()->className());
    out.paused = wait_snapshot([](const session::Snapshot& s) {
      return s.phase == session::Phase::kPaused && s.hold == session::HoldReason::kPaused;
    });
    const auto held_by_stop = [](const session::Snapshot& s) {
      return s.protective_stop && s.hold == session::HoldReason::kStop;
    };
    for (const Qt::Key key : {Qt::Key_Escape, Qt::Key_F12}) {
      QWidget* target = modal->focusWidget() ? modal->focusWidget() : modal;
      QTest::keyClick(target, key);
      const bool held = wait_snapshot(held_by_stop);
      (key == Qt::Key_Escape ? out.esc_held : out.f12_held) = held;
      window_->loop()->release_stop();  // directly, to press the next key on an unlatched stop
      wait_snapshot([](const session::Snapshot& s) { return !s.protective_stop; });
    }
    out.still_open = QApplication::activeModalWidget() == modal;
    if (auto* d = qobject_cast<QDialog*>(modal)) {
      d->reject();
    } else {
      modal->close();
    }
  }

  // Starts an episode, opens a dialog with `open` and presses the keys in it.
  Pressed with_dialog(const std::function<void()>& open) {
    Pressed out;
    if (!window_->loop()) return out;
    window_->loop()->post(session::Command::kStartEpisode);
    if (!wait_snapshot([](const session::Snapshot& s) {
          return s.phase == session::Phase::kTeaching && s.hold == session::HoldReason::kNone;
        }))
      return out;
    QTimer::singleShot(0, window_.get(), [this, &out] { press_keys_in_dialog(out); });
    open();  // returns once the dialog is closed
    return out;
  }

 private slots:
  void init() { open_window(/*scene_view=*/false); }
  void cleanup() { close_window(); }

  void escAndF12StopTheRobotWithEveryDialogOpen() {
    auto settings = test::small_pendulum();
    settings.episode_steps = 1000000;
    QVERIFY(window_->start_session(settings));
    auto* spacemouse = window_->findChild<QAction*>("spaceMouseSettings");
    QVERIFY(spacemouse);
    const std::vector<std::pair<QString, std::function<void()>>> dialogs = {
        {"New session", [this] { window_->new_session(); }},
        {"Load policy", [this] { window_->load_policy(); }},
        {"Save policy", [this] { window_->save_policy(); }},
        {"Load dataset", [this] { window_->load_dataset(); }},
        {"Save dataset", [this] { window_->save_dataset(); }},
        {"Resume recorded session", [this] { window_->resume_session(); }},
        {"Record", [this] { window_->toggle_recording(true); }},
        {"Evaluate agent (its confirmation)", [this] { window_->evaluate(); }},
        {"SpaceMouse settings", [spacemouse] { spacemouse->trigger(); }},
    };
    for (const auto& [name, open] : dialogs) {
      const Pressed p = with_dialog(open);
      QVERIFY2(!p.dialog.isEmpty(), qPrintable(name + ": no modal dialog opened"));
      QVERIFY2(p.paused, qPrintable(name + ": the episode did not pause before the dialog"));
      QVERIFY2(p.esc_held, qPrintable(name + " (" + p.dialog + "): Esc did not stop the robot"));
      QVERIFY2(p.f12_held, qPrintable(name + " (" + p.dialog + "): F12 did not stop the robot"));
      QVERIFY2(p.still_open, qPrintable(name + ": Esc closed the dialog instead of stopping"));
      if (name.startsWith("Load") || name.startsWith("Save") || name.startsWith("Resume") ||
          name == "Record")
        QCOMPARE(p.dialog, QStringLiteral("QFileDialog"));  // Qt's own, not the desktop's
    }
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
  }

  void escInTheWindowStopsTheRobot() {
    auto settings = test::small_pendulum();
    settings.episode_steps = 1000000;
    QVERIFY(window_->start_session(settings));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kTeaching, 5000);
    QTest::keyClick(window_.get(), Qt::Key_Escape);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->protective_stop && snap()->hold == session::HoldReason::kStop,
                             5000);
  }

  void theReleaseConfirmationKeepsItsEscape() {
    auto settings = test::small_pendulum();
    QVERIFY(window_->start_session(settings));
    window_->set_protective_stop(true);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->protective_stop, 5000);
    // Esc in the release dialog is its "Keep it stopped".
    bool saw_box = false;
    QTimer::singleShot(0, window_.get(), [&] {
      QWidget* const modal = open_modal();
      if (!modal) return;
      saw_box = qobject_cast<QMessageBox*>(modal) != nullptr;
      QTest::keyClick(modal->focusWidget() ? modal->focusWidget() : modal, Qt::Key_Escape);
      if (QApplication::activeModalWidget() == modal) modal->close();
    });
    window_->set_protective_stop(false);  // asks
    QVERIFY(saw_box);
    QVERIFY(window_->loop()->stopped());
  }

  // Every hold reason is counted per episode and recorded with the episode.
  void holdReasonsAreCountedAndRecorded() {
    auto settings = test::small_pendulum();
    settings.episode_steps = 1000000;
    settings.record_path = dir_.filePath("holds.cdsession");
    QVERIFY(window_->start_session(settings));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kTeaching, 5000);
    window_->toggle_pause();
    QTRY_VERIFY_WITH_TIMEOUT(
        snap()->episode_held_by_reason[std::size_t(session::HoldReason::kPaused)] > 10, 5000);
    QVERIFY2(window_->phase_text().contains("paused"), qPrintable(window_->phase_text()));
    window_->end_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kIdle, 5000);
    const auto s = snap();
    const std::int64_t paused =
        (*s->episodes)[0].held_by_reason[std::size_t(session::HoldReason::kPaused)];
    QVERIFY(paused > 10);
    window_->end_session();
    const record::SessionStore store(settings.record_path.toStdString(),
                                     record::OpenMode::kReadOnly);
    const QString holds = QString::fromStdString(store.meta(studio::episode_holds_key(0)));
    QVERIFY2(holds.contains(QStringLiteral("\"paused\":%1").arg(paused)), qPrintable(holds));
  }

  void anAgentAloneRunAsksFirst() {
    auto settings = test::small_pendulum();
    settings.episode_steps = 1000000;
    QVERIFY(window_->start_session(settings));
    QStringList asked;
    int answer = 1;  // Cancel
    window_->set_question_handler([&](const QString& title, const QString&, const QStringList&) {
      asked << title;
      return answer;
    });
    window_->evaluate();
    QCOMPARE(asked.size(), 1);
    QTest::qWait(200);
    QCOMPARE(snap()->phase, session::Phase::kIdle);  // declined: nothing starts
    answer = 0;
    window_->evaluate();
    QCOMPARE(asked.size(), 2);
    QTRY_COMPARE_WITH_TIMEOUT(snap()->phase, session::Phase::kEvaluating, 5000);
  }
};

QTEST_MAIN(StopReachableTest)
#include "test_stop_reachable.moc"
