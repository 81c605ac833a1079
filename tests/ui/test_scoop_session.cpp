// The studio's simulated scooping robot with its learning settings: the session dialog's defaults
// for it (rate actions, beta-NLL 1, 10 passes per episode, each marked a departure), a session
// built from them that teaches through rate labels, moves the robot, holds it on a stop and
// records the settings so that resuming keeps them; and a session file from before they were
// stored, which resumes with the values the studio used then and says so.

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QSpinBox>
#include <QStatusBar>
#include <QtTest>
#include <cmath>

#include "cubedagger/record/json.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/ui/main_window.hpp"
#include "cubedagger/ui/session_dialog.hpp"
#include "cubedagger/ui/weight_bars.hpp"
#include "session_recording.hpp"
#include "studio_window_test.hpp"
#include "test_support.hpp"

using namespace cubedagger;

namespace {

// The simulated robot's torso pose in the scene's qpos (x, y, z, yaw, pitch, roll: the model's
// first six joints).
double torso(const session::Snapshot& s, int i) {
  return s.scene.size() > std::size_t(i) ? s.scene[std::size_t(i)] : std::nan("");
}

}  // namespace

class ScoopSessionTest : public test::StudioWindowTest {
  Q_OBJECT
 private:
  // The dialog's settings once the operator has chosen the scooping robot.
  ui::SessionSettings dialog_defaults() {
    ui::SessionDialog d(test::small_pendulum(), factory_->tasks(), factory_->teachers());
    d.findChild<QComboBox*>("task")->setCurrentText("scoop");
    return d.settings();
  }

  // The dialog's scooping-robot defaults, with episodes short enough for a test.
  ui::SessionSettings short_scoop() {
    ui::SessionSettings s = dialog_defaults();
    s.teacher = QStringLiteral("expert");
    s.episode_steps = 120;
    s.rate_hz = 60;
    return s;
  }

 private slots:
  void init() {
    open_window(/*scene_view=*/false);
    window_->set_question_handler(
        [](const QString&, const QString&, const QStringList&) { return 0; });
  }
  void cleanup() { close_window(); }

  void dialogOffersTheLearningSettingsMarked() {
    if (!factory_->tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    ui::SessionDialog d(test::small_pendulum(), factory_->tasks(), factory_->teachers());
    auto* task = d.findChild<QComboBox*>("task");
    auto* action = d.findChild<QComboBox*>("action");
    auto* beta = d.findChild<QDoubleSpinBox*>("nllBeta");
    auto* epochs = d.findChild<QSpinBox*>("epochsPerEpisode");
    auto* action_note = d.findChild<QLabel*>("actionNote");
    auto* beta_note = d.findChild<QLabel*>("nllBetaNote");
    auto* epochs_note = d.findChild<QLabel*>("epochsNote");
    QVERIFY(action && beta && epochs && action_note && beta_note && epochs_note);
    // A simulated task: the paper's loss and one pass; the action space is the robot's only.
    QCOMPARE(d.settings().nll_beta, 0.0);
    QCOMPARE(d.settings().epochs_per_episode, 1);
    QVERIFY(!action->isEnabled());
    QCOMPARE(beta_note->text(), QStringLiteral("the paper's"));
    // The scooping robot: the departures that measurably teach better, each marked so.
    task->setCurrentText("scoop");
    ui::SessionSettings s = d.settings();
    QCOMPARE(s.action, QStringLiteral("rate"));
    QCOMPARE(s.nll_beta, 1.0);
    QCOMPARE(s.epochs_per_episode, 10);
    QCOMPARE(s.hidden, QStringLiteral("512,256"));  // the paper's network stays
    QVERIFY(action->isEnabled());
    for (QLabel* n : {action_note, beta_note, epochs_note})
      QVERIFY2(n->text().startsWith("departure"), qPrintable(n->text()));
    QVERIFY(action->toolTip().contains("14 of 15"));
    // CubeDAgger's sigma_bar is in the action's units: 1 with rate actions.
    QCOMPARE(s.method, QStringLiteral("C3"));
    QCOMPARE(s.sigma_bar, 1.0);
    auto* sigma_note = d.findChild<QLabel*>("sigmaBarNote");
    QVERIFY(sigma_note && sigma_note->text().startsWith("departure"));
    QCOMPARE(s.learning_summary(), test::kScoopDepartures);
    QCOMPARE(s.learning_summary(true), test::kScoopDeparturesShort);
    // EnsembleDAgger keeps the paper's 0.1 (its 14 of 15 were measured with it).
    d.findChild<QComboBox*>("method")->setCurrentText("EV1");
    QCOMPARE(d.settings().sigma_bar, 0.1);
    QCOMPARE(sigma_note->text(), QStringLiteral("the paper's"));
    d.findChild<QComboBox*>("method")->setCurrentText("C3");
    QCOMPARE(d.settings().sigma_bar, 1.0);
    const EngineConfig c = s.engine_config();
    QCOMPARE(c.nll_beta, 1.0);
    QCOMPARE(c.epochs_per_episode, 10);
    // The paper's values are one choice away, and then marked as the paper's.
    action->setCurrentIndex(action->findData("target"));
    beta->setValue(0);
    epochs->setValue(1);
    for (QLabel* n : {action_note, beta_note, epochs_note, sigma_note})
      QCOMPARE(n->text(), QStringLiteral("the paper's"));
    QCOMPARE(d.settings().sigma_bar, 0.1);  // with target poses, the paper's
    // The protocol's AdaTerm bias correction stays (the dialog does not offer it).
    QCOMPARE(d.settings().learning_summary(),
             QStringLiteral("adaptive bias correction (departures from the paper)"));
    d.restore_defaults();
    QCOMPARE(d.settings().action, QStringLiteral("rate"));
    QCOMPARE(d.settings().epochs_per_episode, 10);
    QCOMPARE(d.settings().sigma_bar, 1.0);
  }

  void rateSessionMovesTheRobotAndAStopHoldsIt() {
    if (!factory_->tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    ui::SessionSettings s = short_scoop();
    s.method = "EV1";  // the expert's action runs at first
    s.apply_method_defaults();
    s.episode_steps = 100000;  // the stop ends this one
    QVERIFY2(window_->start_session(s), qPrintable(window_->error_text()));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->has_record && snap()->record.has_expert, 30000);
    const double x0 = torso(*snap(), 0), z0 = torso(*snap(), 2);
    QVERIFY(std::isfinite(x0) && std::isfinite(z0));
    // The rate-limited expert's labels are rates: the field expert first raises the net and
    // drives on at full speed, so some label is at the end of the range.
    QTRY_VERIFY_WITH_TIMEOUT(snap()->record.expert_action.cwiseAbs().maxCoeff() > 0.99 &&
                                 snap()->record.expert_action.cwiseAbs().maxCoeff() <= 1.0,
                             10000);
    // And the robot moves: a rate is integrated into its target.
    QTRY_VERIFY_WITH_TIMEOUT(
        std::abs(torso(*snap(), 0) - x0) + std::abs(torso(*snap(), 2) - z0) > 0.05, 20000);
    // The protective stop holds it where it is: the hold is the rate that brings the target
    // back onto the measured pose, so once the filter has caught up the torso stands still.
    window_->findChild<QAction*>("protectiveStop")->trigger();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->protective_stop, 10000);
    QCOMPARE(snap()->hold, session::HoldReason::kStop);
    // Counted in the loop's ticks (60 Hz), not in wall time, so that a loaded machine whose loop
    // misses deadlines gives the filter the same 0.7 s of robot time to catch up.
    const std::int64_t stop_tick = snap()->tick;
    QTRY_VERIFY_WITH_TIMEOUT(snap()->tick > stop_tick + 42, 30000);
    const auto held = snap();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->tick > held->tick + 60, 30000);
    const auto later = snap();
    for (int i = 0; i < 3; ++i)
      QVERIFY2(std::abs(torso(*later, i) - torso(*held, i)) < 0.005,
               qPrintable(QStringLiteral("torso %1 moved from %2 to %3 while stopped")
                              .arg(i)
                              .arg(torso(*held, i))
                              .arg(torso(*later, i))));
    QVERIFY(later->command.cwiseAbs().maxCoeff() < 0.05);  // holding: no rate left to send
    window_->end_session();
  }

  void aDevicesDeflectionIsTheRateLabel() {
    // The keyboard, through the same path as a SpaceMouse (session::DeviceTeacher): with rate
    // actions its reading is the label itself, not a target it moves.
    if (!factory_->tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    ui::SessionSettings s = short_scoop();
    s.teacher = QStringLiteral("keyboard");
    s.method = QStringLiteral("BC");  // the teacher's action runs
    s.apply_method_defaults();
    s.episode_steps = 100000;
    QVERIFY2(window_->start_session(s), qPrintable(window_->error_text()));
    window_->activateWindow();
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->has_record && snap()->record.has_expert, 30000);
    const double x0 = torso(*snap(), 0);
    QTest::keyPress(window_.get(), Qt::Key_W);  // x at half deflection
    QTRY_VERIFY_WITH_TIMEOUT(snap()->record.expert_action[0] == 0.5, 5000);
    QCOMPARE(snap()->record.expert_action[2], 0.0);
    // Half the speed limit (0.3 m/s) for a while moves the torso forward.
    QTRY_VERIFY_WITH_TIMEOUT(torso(*snap(), 0) > x0 + 0.05, 10000);
    QTest::keyRelease(window_.get(), Qt::Key_W);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->record.expert_action[0] == 0.0, 5000);
    window_->end_session();
  }

  void theSimulatedTeachersGiveRatesAndMoveTheRobot() {
    // The simulated human (the rate-limited expert's labels, late and noisy) and the simulated
    // operator (its deflection toward the field expert's goal is the label).
    if (!factory_->tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    for (const char* teacher : {"human", "operator", "person"}) {
      if (!factory_->teachers().contains(teacher)) continue;
      ui::SessionSettings s = short_scoop();
      s.teacher = QString::fromLatin1(teacher);
      s.method = QStringLiteral("BC");  // the teacher's action runs
      s.episode_steps = 100000;
      QVERIFY2(window_->start_session(s), qPrintable(window_->error_text()));
      window_->start_episode();
      QTRY_VERIFY_WITH_TIMEOUT(snap()->has_record && snap()->record.has_expert, 30000);
      const double x0 = torso(*snap(), 0), z0 = torso(*snap(), 2);
      QTRY_VERIFY2_WITH_TIMEOUT(
          std::abs(torso(*snap(), 0) - x0) + std::abs(torso(*snap(), 2) - z0) > 0.05, teacher,
          20000);
      QVERIFY(snap()->record.expert_action.cwiseAbs().maxCoeff() <= 1.0);
      window_->end_session();
    }
  }

  void defaultsAreRecordedAndResumed() {
    if (!factory_->tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    const QString file = dir_.filePath("rate.cdsession");
    ui::SessionSettings s = short_scoop();
    s.heads = 4;  // quicker training; the learning settings are the dialog's
    s.hidden = QStringLiteral("64,64");
    s.auto_episodes = 2;
    s.auto_evaluate_every = 0;
    s.record_path = file;
    QVERIFY2(window_->start_session(s), qPrintable(window_->error_text()));
    window_->start_episode();
    QTRY_VERIFY_WITH_TIMEOUT(snap()->phase == session::Phase::kFinished, 90000);
    QVERIFY(snap()->dataset_rows > 0);
    QTRY_VERIFY_WITH_TIMEOUT(snap()->training.epoch >= 10, 60000);  // 10 passes after episode 1
    window_->end_session();
    QVERIFY2(window_->error_text().isEmpty(), qPrintable(window_->error_text()));
    const auto recorded = studio::read_recorded_session(file.toStdString());
    QCOMPARE(recorded.action, std::string("rate"));
    QCOMPARE(recorded.config.nll_beta, 1.0);
    QCOMPARE(recorded.config.epochs_per_episode, 10);
    QVERIFY(recorded.not_stored.empty());
    QVERIFY(recorded.config.optimizer.bias_correction == BiasCorrection::kAdaptive);

    // Resumed, the session keeps them.
    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QCOMPARE(window_->settings().action, QStringLiteral("rate"));
    QCOMPARE(window_->settings().nll_beta, 1.0);
    QCOMPARE(window_->settings().epochs_per_episode, 10);
    QCOMPARE(window_->loop()->engine().config().nll_beta, 1.0);
    QCOMPARE(window_->loop()->engine().config().epochs_per_episode, 10);
    window_->end_session();

    // A file from before they were stored: the same episodes without the action space and the
    // passes per episode in their parameters.
    {
      record::SessionStore store(file.toStdString(), record::OpenMode::kReadWrite);
      store.begin_transaction();
      for (record::EpisodeInfo e : store.episodes()) {
        record::Json j = record::json_parse(e.params_json);
        j.erase("environment");
        j.erase("epochs_per_episode");
        j.erase("normalization");
        e.params_json = record::json_dump(j);
        store.put_episode(e);
      }
      store.commit();
      QCOMPARE(store.verify(), std::string("ok"));
    }
    const auto old = studio::read_recorded_session(file.toStdString());
    QVERIFY(old.action.empty());
    QCOMPARE(old.config.epochs_per_episode, 1);
    QVERIFY2(window_->resume_from(file), qPrintable(window_->error_text()));
    QCOMPARE(window_->settings().action, QStringLiteral("target"));
    QCOMPARE(window_->settings().epochs_per_episode, 1);
    QCOMPARE(window_->settings().nll_beta, 1.0);  // stored, so kept
    QCOMPARE(window_->loop()->engine().config().epochs_per_episode, 1);
    // The input normalisation of that time, not today's preset.
    QVERIFY(window_->loop()->engine().config().normalization == InputNormalization::kEveryEpoch);
    QVERIFY2(window_->settings().learning_summary().contains("input normalisation every-epoch"),
             qPrintable(window_->settings().learning_summary()));
    const QString said = window_->statusBar()->currentMessage();
    QVERIFY2(said.contains("action space (target pose)") && said.contains("passes per episode") &&
                 said.contains("input normalisation (every-epoch)") &&
                 said.contains("the values the studio used then"),
             qPrintable(said));
    window_->end_session();
  }
};

QTEST_MAIN(ScoopSessionTest)
#include "test_scoop_session.moc"
