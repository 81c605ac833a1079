// QtTest drives the main window through whole sessions on the small simulated task.

#include <QAction>
#include <QtTest>

#include "cubedagger/ui/device_panel.hpp"
#include "cubedagger/ui/dimension_strip.hpp"
#include "cubedagger/ui/image_view.hpp"
#include "cubedagger/ui/keyboard_input.hpp"
#include "cubedagger/ui/main_window.hpp"
#include "cubedagger/ui/metrics_plot.hpp"
#include "cubedagger/ui/safety_controls.hpp"
#include "cubedagger/ui/weight_bars.hpp"
#include "session_recording.hpp"
#include "studio_factory.hpp"
#include "studio_window_test.hpp"
#include "test_support.hpp"

using namespace cubedagger;

class MainWindowTest : public test::StudioWindowTest {
  Q_OBJECT
 private:
  QStringList asked_;  // questions the window asked the operator
  int answer_ = 0;     // the answer the test gives

 private slots:
  void init() {
    open_window();
    asked_.clear();
    answer_ = 0;
    window_->set_question_handler([this](const QString&, const QString& text, const QStringList&) {
      asked_ << text;
      return answer_;
    });
  }
  void cleanup() { close_window(); }

  void widgetsFollowTheEngineRecords() {
    auto settings = test::small_pendulum();
    settings.episode_steps = 100000;  // the operator ends this one
    QVERIFY(window_->start_session(settings));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(window_->history().size() > 15, 30000);
    // Hold the episode so that the snapshot stands still, then compare what is drawn with the
    // engine's record in it.
    window_->toggle_pause();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kPaused, 5000);
    QTest::qWait(50);
    window_->refresh();
    const auto s = snap();
    const Vec& drawn = window_->weight_bars()->weights();
    QCOMPARE(drawn.size(), s->record.weights.size());
    QCOMPARE(drawn.size(), 5);  // K = 4 candidates and the expert
    for (int k = 0; k < drawn.size(); ++k) QCOMPARE(drawn[k], s->record.weights[k]);
    QVERIFY(!window_->weight_bars()->steering_text().contains("waiting"));
    QCOMPARE(int(window_->strips().size()), 1);  // the pendulum has one action dimension
    ui::DimensionStrip* strip = window_->strips()[0];
    QCOMPARE(strip->p_text(), ui::format_p(s->record.p[0]));
    QCOMPARE(strip->rho_text(), QString::number(s->record.rho[0], 'f', 3));
    strip->grab();
    QCOMPARE(strip->drawn_samples(), window_->history().size());
    QCOMPARE(window_->history().newest().expert[0], s->record.expert_action[0]);
    QCOMPARE(s->command[0], 0.0);  // paused: the pendulum's hold is no torque
    QVERIFY(window_->loop_status_text().contains("Hz"));

    // Resume, then end the episode: its metrics appear, and an epoch trains.
    window_->toggle_pause();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kTeaching, 5000);
    window_->end_episode();
    QTRY_VERIFY_WITH_TIMEOUT(window_->metrics()->episode_count() >= 1, 20000);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->training.epoch >= 1, 20000);
    QTRY_COMPARE_WITH_TIMEOUT(window_->device_panel()->training_percent(), 100, 10000);
    QVERIFY(window_->frames() > 10);
  }

  void protectiveStopZeroesTheCommand() {
    auto settings = test::small_pendulum();
    settings.method = "EV1";  // the expert's action runs at first
    settings.apply_method_defaults();
    settings.episode_steps = 100000;
    QVERIFY(window_->start_session(settings));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(window_->history().size() > 5, 30000);
    auto* stop = window_->findChild<QAction*>("protectiveStop");
    QVERIFY(stop);
    stop->trigger();  // as the operator's click
    QVERIFY(stop->isChecked());
    QTRY_VERIFY_WITH_TIMEOUT(snap()->protective_stop, 10000);
    const std::int64_t tick = snap()->tick;
    QTRY_VERIFY_WITH_TIMEOUT(snap()->tick > tick + 30, 5000);
    for (int i = 0; i < 20; ++i) {
      const auto s = snap();
      QVERIFY(s->protective_stop);
      QCOMPARE(s->command[0], 0.0);
      QTest::qWait(5);
    }
    QTRY_VERIFY_WITH_TIMEOUT(window_->weight_bars()->steering_text().contains("PROTECTIVE STOP"),
                             10000);
    // Latched: it stays until released, whatever the episode does; a second press of the stop
    // (Esc or F12 again) changes nothing.
    window_->start_episode();
    stop->trigger();
    QVERIFY(stop->isChecked());
    // The start is a command the loop's thread handles later: wait until it has been refused.
    QTRY_VERIFY_WITH_TIMEOUT(!snap()->refused.empty(), 10000);
    QVERIFY(snap()->protective_stop);
    QCOMPARE(snap()->command[0], 0.0);
    QVERIFY(!snap()->refused.empty());  // the start was refused, and says why
    QCOMPARE(snap()->stopped_episodes, 1);
    QCOMPARE(snap()->teaching_episodes, 0);
    // The release is a labelled action with a confirmation: declining keeps the stop.
    auto* release = window_->findChild<QAction*>("releaseProtectiveStop");
    QVERIFY(release);
    QVERIFY(release->isEnabled());
    auto* safety = window_->findChild<ui::SafetyControls*>();
    QVERIFY(safety);
    int asked = 0;
    safety->confirm = [&](QWidget*) {
      ++asked;
      return false;
    };
    release->trigger();
    QCOMPARE(asked, 1);
    QTest::qWait(50);
    QVERIFY(snap()->protective_stop);
    QVERIFY(stop->isChecked());
    safety->confirm = [&](QWidget*) {
      ++asked;
      return true;
    };
    release->trigger();
    QCOMPARE(asked, 2);
    QVERIFY(!stop->isChecked());
    QTRY_VERIFY_WITH_TIMEOUT(!snap()->protective_stop, 10000);
    QCOMPARE(snap()->phase, session::Phase::kIdle);  // nothing starts by itself
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(
        snap()->phase == session::Phase::kTeaching && snap()->command[0] != 0.0, 5000);
  }

  void deviceFaultIsAStatusNotACrash() {
    // A SpaceMouse that cannot be reached (no spacenavd, or no device on it): the session runs,
    // the episode pauses with the reason, the robot holds, the agent never acts, and the device
    // panel says what is wrong.
    QVERIFY(window_->start_session(test::small_pendulum("spacemouse")));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->episode_held_ticks > 5, 10000);
    const auto s = snap();
    QVERIFY(s->teacher_status.health != devices::Health::kOk || !s->input.connected);
    QCOMPARE(s->phase, session::Phase::kPaused);
    QCOMPARE(s->hold, session::HoldReason::kTeacherLost);
    QVERIFY2(QString::fromStdString(s->pause_reason).startsWith("teacher lost"),
             s->pause_reason.c_str());
    QVERIFY(!s->has_record);  // the agent was never stepped
    QCOMPARE(s->dataset_rows, 0);
    const QString text = window_->device_panel()->input_status_text();
    QVERIFY2(!text.contains("<b>OK</b>") || !s->input.connected, qPrintable(text));
    QVERIFY(!QString::fromStdString(s->teacher_status.message).isEmpty());
    window_->refresh();
    QTRY_VERIFY_WITH_TIMEOUT(window_->phase_text().contains("teacher lost"), 10000);
  }

  void keyboardTeachesThroughQtKeyEvents() {
    // An episode long enough (30 s at 200 Hz) that it is still running when the key is
    // released on a loaded machine: a finished episode records no step after the release.
    auto s = test::small_pendulum("keyboard");
    s.episode_steps = 6000;
    QVERIFY(window_->start_session(s));
    window_->activateWindow();
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(window_->history().size() > 3, 30000);
    QTest::keyPress(window_.get(), Qt::Key_W);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->input.axes[0] == 0.5, 10000);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->record.has_expert && snap()->record.expert_action[0] == 0.5,
                             10000);
    QTest::keyRelease(window_.get(), Qt::Key_W);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->record.expert_action[0] == 0.0, 10000);
  }

  void badSessionShowsTheReason() {
    auto s = test::small_pendulum();
    s.task = "no-such-task";
    QVERIFY(!window_->start_session(s));
    QVERIFY2(window_->error_text().contains("no-such-task"), qPrintable(window_->error_text()));
    QVERIFY(window_->error_text().contains("pendulum"));  // names the known tasks
    QVERIFY(window_->loop() == nullptr);
  }

  void policyAndDatasetRoundTrip() {
    auto s = test::small_pendulum();
    s.auto_episodes = 1;
    QVERIFY(window_->start_session(s));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 20000);
    const QString policy = dir_.filePath("p.cdp"), data = dir_.filePath("d.cdd");
    QVERIFY(window_->save_policy_to(policy));
    QVERIFY(window_->save_dataset_to(data));
    QVERIFY(QFileInfo(policy).size() > 0);
    const std::int64_t rows = snap()->dataset_rows;
    QCOMPARE(rows, 60);
    // A fresh session takes both back.
    QVERIFY(window_->start_session(test::small_pendulum()));
    QVERIFY(window_->load_policy_from(policy));
    QVERIFY(window_->load_dataset_from(data));
    QTRY_COMPARE_WITH_TIMEOUT(snap()->dataset_rows, rows, 5000);
    QVERIFY(window_->error_text().isEmpty());
    // A file that is not a dataset is refused with the reason.
    QFile junk(dir_.filePath("junk.cdd"));
    QVERIFY(junk.open(QIODevice::WriteOnly));
    junk.write("not a dataset");
    junk.close();
    QVERIFY(!window_->load_dataset_from(junk.fileName()));
    QVERIFY(window_->error_text().contains("not a CubeDAgger dataset"));
  }

  void savedFilesGetTheirExtensionAndLoadsReplaceOrAppend() {
    auto s = test::small_pendulum();
    s.auto_episodes = 1;
    QVERIFY(window_->start_session(s));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 20000);
    QVERIFY(window_->save_policy_to(dir_.filePath("policy")));
    QVERIFY(window_->save_dataset_to(dir_.filePath("data")));
    QVERIFY(QFileInfo::exists(dir_.filePath("policy.cdp")));
    QVERIFY(QFileInfo::exists(dir_.filePath("data.cdd")));
    QVERIFY(!QFileInfo::exists(dir_.filePath("data")));
    QTRY_VERIFY_WITH_TIMEOUT(!snap()->training.running, 20000);
    QVERIFY(window_->load_dataset_from(dir_.filePath("data.cdd"), /*replace=*/false));
    QTRY_COMPARE_WITH_TIMEOUT(snap()->dataset_rows, 120, 5000);
    QVERIFY(window_->load_dataset_from(dir_.filePath("data.cdd"), /*replace=*/true));
    QTRY_COMPARE_WITH_TIMEOUT(snap()->dataset_rows, 60, 5000);
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
  }

  void discardingASessionAsksFirst() {
    auto s = test::small_pendulum();
    s.auto_episodes = 1;
    QVERIFY(window_->start_session(s));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 20000);
    answer_ = 1;  // Cancel
    QVERIFY(!window_->close());
    QVERIFY(window_->isVisible());
    QCOMPARE(asked_.size(), 1);
    QVERIFY2(asked_[0].contains("60 dataset rows"), qPrintable(asked_[0]));
    QVERIFY(window_->loop() != nullptr);
    answer_ = 0;  // End the session
    QVERIFY(window_->close());
    QCOMPARE(asked_.size(), 2);
  }

  void recordsAndResumesASession() {
    const QString file = dir_.filePath("taught.cdsession");
    auto s = test::small_pendulum();
    s.auto_episodes = 2;
    s.auto_evaluate_every = 2;
    s.record_path = file;
    QVERIFY(window_->start_session(s));
    QVERIFY(window_->findChild<QAction*>("recordSession")->isChecked());
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 30000);
    QTRY_VERIFY_WITH_TIMEOUT(!window_->metrics()->evaluation_text().isEmpty(), 5000);
    QVERIFY2(window_->metrics()->evaluation_text().contains("agent alone"),
             qPrintable(window_->metrics()->evaluation_text()));
    const std::int64_t rows = snap()->dataset_rows;
    QCOMPARE(rows, 120);
    window_->end_session();
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));

    // Resumed: the settings, the dataset and the policy come back; episodes follow on.
    window_->set_question_handler(
        [](const QString&, const QString&, const QStringList&) { return 0; });
    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QCOMPARE(window_->settings().hidden, QStringLiteral("16,16"));
    QCOMPARE(window_->settings().heads, 4);
    QTRY_COMPARE_WITH_TIMEOUT(snap()->dataset_rows, rows, 5000);
    QVERIFY(window_->findChild<QAction*>("recordSession")->isChecked());
    window_->start_episode();  // the same automatic schedule: 2 taught, then an evaluation
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 30000);
    window_->end_session();
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
    const auto recorded = studio::read_recorded_session(file.toStdString());
    QCOMPARE(recorded.episodes, 6);  // twice 2 taught and 1 evaluation, numbered on
    QCOMPARE(recorded.next_episode, 6);
    QCOMPARE(recorded.task, std::string("pendulum"));
    QCOMPARE(recorded.config.policy.heads, 4);

    // A new recording into a file that holds a session is refused with the way out.
    auto again = test::small_pendulum();
    again.record_path = file;
    QVERIFY(!window_->start_session(again));
    QVERIFY2(window_->error_text().contains("resume it"), qPrintable(window_->error_text()));
  }

  void recordingSwitchesOnBetweenEpisodes() {
    auto s = test::small_pendulum();
    QVERIFY(window_->start_session(s));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(window_->history().size() > 5, 30000);
    const QString file = dir_.filePath("later");
    QVERIFY(window_->record_to(file));  // from the next episode on
    QVERIFY(window_->findChild<QAction*>("recordSession")->isChecked());
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kIdle, 20000);
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->episodes && snap()->episodes->size() >= 2, 20000);
    window_->end_session();
    const auto recorded = studio::read_recorded_session((file + ".cdsession").toStdString());
    QCOMPARE(recorded.episodes, 1);
  }

  void everyTaskHasAThreeDimensionalSceneView() {
    for (const char* task : {"pendulum", "pusher", "halfcheetah-headstand", "hexaant"}) {
      auto s = test::small_pendulum();
      s.task = task;
      QVERIFY(window_->start_session(s));
      window_->start_episode();
      auto* view = window_->findChild<ui::ImageView*>("sceneView");
      QVERIFY(view);
      QTRY_VERIFY2_WITH_TIMEOUT(view->has_image(), qPrintable(view->placeholder()), 15000);
      const ui::SceneViewStats st = window_->factory().scene_stats();
      QVERIFY2(st.three_d && st.error.isEmpty(), qPrintable(st.error));
      // Orbiting renders a new view.
      const QImage before = view->grab().toImage();
      const std::int64_t frames = window_->factory().scene_stats().frames;
      window_->toggle_pause();
      emit view->camera_moved(0, 0.3, 0.1);
      QTRY_VERIFY_WITH_TIMEOUT(window_->factory().scene_stats().frames > frames, 10000);
      // The rendered frame reaches the view through the event loop: wait for it, not 100 ms.
      QTRY_VERIFY2_WITH_TIMEOUT((window_->refresh(), view->grab().toImage() != before), task,
                                10000);
      window_->end_session();
    }
  }

  void settingsPersistBetweenRuns() {
    auto s = test::small_pendulum();
    s.method = "C2";
    s.seed = 17;
    QVERIFY(window_->start_session(s));
    window_->close();
    window_.reset();
    store_->sync();
    QSettings again(dir_.filePath("settings.ini"), QSettings::IniFormat);
    ui::MainWindow second(*factory_, again);
    QCOMPARE(second.settings().method, QStringLiteral("C2"));
    QCOMPARE(second.settings().seed, 17);
    QCOMPARE(second.settings().hidden, QStringLiteral("16,16"));
  }
};

QTEST_MAIN(MainWindowTest)
#include "test_main_window.moc"
