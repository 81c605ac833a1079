// The replay window: it opens a recorded session and shows the step under the cursor (its
// values, its frame), plays, steps with the keys, and names what is wrong with a file it cannot
// replay; and the studio program records frames (--record-frames) and replays them (--replay).

#include <QProcess>
#include <QtTest>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "cubedagger/record/frame_codec.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/ui/dimension_strip.hpp"
#include "cubedagger/ui/replay_window.hpp"
#include "cubedagger/ui/weight_bars.hpp"
#include "framed_session.hpp"

using namespace cubedagger;

namespace {

constexpr int kS = 4, kA = 3, kK = 3;

// Step values that name their place: p_i = 1 + episode + step / 100 + i / 10.
void fill(StepRecord& r, int e, int s) {
  r.episode = e;
  r.step = s;
  r.time_s = s / 30.0;
  r.has_expert = true;
  r.source = ActionSource::kConsensus;
  r.state.setConstant(float(s));
  for (int i = 0; i < kA; ++i) {
    r.p[i] = 1 + e + s / 100.0 + i / 10.0;
    r.rho[i] = 0.5 + i;
    r.expert_action[i] = 0.1 * i;
    r.agent_action[i] = -0.1 * i;
    r.executed[i] = 0.01 * s;
  }
  for (int k = 0; k <= kK; ++k) r.weights[k] = (k == kK ? 0.7 : 0.1);
}

// `episodes` episodes of `steps` steps (the last an agent-alone evaluation), a frame every
// `every` steps (0: none), each a flat image whose grey level is the step.
void write_session(const QString& file, int episodes, int steps, int every) {
  record::test::FramedSession s(kK, kA, kS);
  s.step = [](StepRecord& r, int e, int t) {
    fill(r, e, t);
    return 1.0;
  };
  s.image = [](int t) { return cv::Mat(240, 320, CV_8UC3, cv::Scalar(t, t, t)); };
  s.first_camera_frame = 500;
  s.score = [](int e) { return 3.0 + e; };
  // The result the studio stores for its panel of evaluations, for the first episode only.
  s.before_commit = [](record::SessionStore& store) {
    store.set_meta("episode_result/0",
                   R"({"diff":0.125,"evaluation":false,"expert_share":0.75,"score":3.0,)"
                   R"("steps":1,"stopped":false,"terminated":false})");
  };
  QVERIFY(record::test::write_framed_session(file.toStdString(), episodes, steps, every, s));
}

}  // namespace

class ReplayTest : public QObject {
  Q_OBJECT
 private slots:
  void showsTheRightStepAfterASeek() {
    QTemporaryDir dir;
    const QString file = dir.filePath("s.cdsession");
    write_session(file, 3, 50, 1);
    ui::ReplayWindow w;
    w.show();
    QVERIFY2(w.open(file), qPrintable(w.error_text()));
    QCOMPARE(w.steps(), 150);
    QCOMPARE(w.position(), 0);
    QVERIFY(w.seek(73));  // episode 1, step 23
    QCOMPARE(w.shown().key.episode, 1);
    QCOMPARE(w.shown().key.step, 23);
    for (int i = 0; i < kA; ++i) {
      QCOMPARE(w.dimension_cell(i, 0), ui::format_p(1 + 1 + 23 / 100.0 + i / 10.0));
      QCOMPARE(w.dimension_cell(i, 2), QString::number(0.1 * i, 'f', 3));
      QCOMPARE(w.dimension_cell(i, 4), QString::number(0.23, 'f', 3));
    }
    QCOMPARE(w.weight_bars().weights()[kK], 0.7);
    QVERIFY2(w.weight_bars().steering_text().contains("70"),
             qPrintable(w.weight_bars().steering_text()));
    QVERIFY(w.frame_shown());
    QCOMPARE(w.shown().image.at<cv::Vec3b>(10, 10)[0], 23);  // the grey level is the step
    QVERIFY2(w.frame_text().contains("camera frame 523"), qPrintable(w.frame_text()));
    QVERIFY2(w.position_text().contains("teaching episode 1, step 23"),
             qPrintable(w.position_text()));
    QVERIFY(w.seek(149));
    QVERIFY2(w.position_text().contains("evaluation (agent alone) 2"),
             qPrintable(w.position_text()));
    QVERIFY2(w.scores_text().contains("score 5"), qPrintable(w.scores_text()));
    QVERIFY2(w.scores_text().contains("evaluations' scores over the session: 5"),
             qPrintable(w.scores_text()));
    QCOMPARE(w.episode_cell(0, 4), QString("3"));
    QCOMPARE(w.episode_cell(0, 5), QString("0.750"));
    QCOMPARE(w.episode_cell(0, 6), QString("0.125"));
    QCOMPARE(w.episode_cell(1, 5), QString());  // no stored result
    QCOMPARE(w.episode_cell(2, 1), QString("agent alone"));
  }

  void playAdvancesAndTheKeysStep() {
    QTemporaryDir dir;
    const QString file = dir.filePath("s.cdsession");
    write_session(file, 2, 200, 5);
    ui::ReplayWindow w;
    w.show();
    QVERIFY2(w.open(file), qPrintable(w.error_text()));
    QTest::keyClick(&w, Qt::Key_Right);
    QCOMPARE(w.position(), 1);
    QTest::keyClick(&w, Qt::Key_Right, Qt::ShiftModifier);
    QCOMPARE(w.position(), 11);
    QTest::keyClick(&w, Qt::Key_Left);
    QCOMPARE(w.position(), 10);
    // Step 10 kept a frame, step 12 shows the one kept at step 10.
    QVERIFY(w.seek(12));
    QVERIFY2(w.frame_text().contains("kept 2 steps before"), qPrintable(w.frame_text()));
    QTest::keyClick(&w, Qt::Key_PageDown);
    QCOMPARE(w.position(), 200);  // the next episode's start
    QTest::keyClick(&w, Qt::Key_Home);
    QCOMPARE(w.position(), 0);
    QTest::keyClick(&w, Qt::Key_Space);
    QVERIFY(w.playing());
    // At the recorded 30 Hz, 30 steps take a second.
    QTRY_VERIFY_WITH_TIMEOUT(w.position() >= 30, 5000);
    QTest::keyClick(&w, Qt::Key_Space);
    QVERIFY(!w.playing());
    const std::int64_t stopped_at = w.position();
    QTest::qWait(200);
    QCOMPARE(w.position(), stopped_at);
    // Faster: 16x plays to the end and stops there.
    w.set_speed(16);
    w.set_playing(true);
    QTRY_VERIFY_WITH_TIMEOUT(!w.playing(), 10000);
    QCOMPARE(w.position(), w.steps() - 1);
  }

  void aSessionWithoutFramesSaysSo() {
    QTemporaryDir dir;
    const QString file = dir.filePath("s.cdsession");
    write_session(file, 1, 10, 0);
    ui::ReplayWindow w;
    QVERIFY2(w.open(file), qPrintable(w.error_text()));
    QVERIFY(!w.frame_shown());
    QVERIFY2(w.frame_text().contains("frames off"), qPrintable(w.frame_text()));
    QVERIFY2(w.frame_text().contains("--record-frames"), qPrintable(w.frame_text()));
  }

  void badFilesAreRefusedNamingTheProblem() {
    QTemporaryDir dir;
    ui::ReplayWindow w;
    QVERIFY(!w.open(dir.filePath("missing.cdsession")));
    QVERIFY2(w.error_text().contains("does not exist"), qPrintable(w.error_text()));
    QVERIFY(!w.is_open());
    QFile text(dir.filePath("notes.cdsession"));
    QVERIFY(text.open(QIODevice::WriteOnly));
    text.write("my notes\n");
    text.close();
    QVERIFY(!w.open(text.fileName()));
    QVERIFY2(w.error_text().contains("not a CubeDAgger session"), qPrintable(w.error_text()));
    // A good file, then a bad one: the window keeps showing the good one.
    const QString good = dir.filePath("good.cdsession");
    write_session(good, 1, 10, 1);
    QVERIFY(w.open(good));
    QVERIFY(w.seek(4));
    QVERIFY(!w.open(dir.filePath("missing.cdsession")));
    QCOMPARE(w.position(), 4);
    QVERIFY(w.frame_shown());
    QTRY_COMPARE_WITH_TIMEOUT(w.check_text(), QString("file check: ok"), 20000);
  }

  void aDamagedFileIsReportedByTheBackgroundCheck() {
    QTemporaryDir dir;
    const QString file = dir.filePath("s.cdsession");
    write_session(file, 2, 200, 1);
    {
      // Damage a page in the middle (the steps' and frames' b-trees).
      QFile f(file);
      QVERIFY(f.open(QIODevice::ReadWrite));
      QVERIFY(f.seek(f.size() / 2));
      f.write(QByteArray(8192, '\x5a'));
    }
    ui::ReplayWindow w;
    if (!w.open(file)) {  // the damage was in what the open reads
      QVERIFY2(w.error_text().contains("corrupt") || w.error_text().contains("damaged"),
               qPrintable(w.error_text()));
      return;
    }
    QTRY_VERIFY_WITH_TIMEOUT(w.check_text().startsWith("FILE DAMAGED"), 20000);
    // Closing while a check runs ends it early.
    auto* other = new ui::ReplayWindow;
    QVERIFY(other->open(file) || !other->error_text().isEmpty());
    delete other;
  }

  void theStudioRecordsFramesAndReplaysThem() {
    const QString exe = qEnvironmentVariable("CUBEDAGGER_STUDIO_EXE");
    QTemporaryDir dir;
    const QString file = dir.filePath("scoop.cdsession");
    QProcess p;
    p.start(exe, {"--offscreen",      "--lockstep", "--settings", dir.filePath("s.ini"),
                  "--task",           "scoop",      "--episodes", "1",
                  "--evaluate-every", "0",          "--steps",    "40",
                  "--heads",          "2",          "--hidden",   "8",
                  "--scene-fps",      "0",          "--record",   file,
                  "--record-frames",  "4"});
    QVERIFY(p.waitForFinished(200000));
    QVERIFY2(p.exitCode() == 0, qPrintable(p.readAllStandardOutput() + p.readAllStandardError()));
    {
      record::SessionStore store(file.toStdString(), record::OpenMode::kReadOnly);
      QCOMPARE(store.schema_version(), record::kSessionSchemaVersion);
      QCOMPARE(store.verify(), std::string("ok"));
      // Steps 0, 4, ..., 36 ask for a frame; a request the encoder had not taken yet when the
      // next came is replaced by it (the loop never waits), so on a loaded machine some may be
      // missing, never one at another step.
      const auto keys = store.frame_keys();
      QVERIFY2(!keys.empty() && keys.size() <= 10, qPrintable(QString::number(keys.size())));
      for (const auto& k : keys) QCOMPARE(k.step % 4, 0);
      const auto options =
          record::frame_options_from_json(store.meta(record::kFrameOptionsKey), "s");
      QCOMPARE(options.every_steps, 4);
      const auto frame = store.frame_at_or_before({0, 39});
      QVERIFY(frame);
      QCOMPARE(frame->width, 160);  // the protocol camera's 160 x 120, not scaled
      QCOMPARE(frame->height, 120);
    }
    QProcess r;
    r.start(exe, {"--offscreen", "--replay", file});
    QVERIFY(r.waitForFinished(60000));
    const QString out = QString::fromUtf8(r.readAllStandardOutput());
    QVERIFY2(r.exitCode() == 0, qPrintable(out + r.readAllStandardError()));
    QVERIFY2(out.contains("40 steps"), qPrintable(out));
    QVERIFY2(out.contains("frame: camera frame"), qPrintable(out));

    QProcess bad;
    bad.start(exe, {"--offscreen", "--replay", dir.filePath("none.cdsession")});
    QVERIFY(bad.waitForFinished(60000));
    QCOMPARE(bad.exitCode(), 1);
    const QString err = QString::fromUtf8(bad.readAllStandardError());
    QVERIFY2(err.contains("cannot replay") && err.contains("does not exist"), qPrintable(err));
  }
};

QTEST_MAIN(ReplayTest)
#include "test_replay.moc"
