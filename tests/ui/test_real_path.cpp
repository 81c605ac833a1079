// The studio's real path end to end, as a user with a robot runs it: the simulated scooping robot
// serves in a process of its own behind the UDP robot link and streams its camera as MJPEG over
// HTTP; the studio (offscreen) teaches it a few episodes through the link, the camera stream
// (OpenCV), the encoder and the echo-state network. Halfway, the studio is frozen (SIGSTOP) for a
// second: the robot side must hold the last target 100 ms after the last datagram and stop
// safely at 500 ms, and go on when the commands come back.

#include <signal.h>

#include <QProcess>
#include <QRegularExpression>
#include <QtTest>

class RealPathTest : public QObject {
  Q_OBJECT
 private:
  static QString env(const char* name) { return qEnvironmentVariable(name); }

  static QString read_file(const QString& path) {
    QFile f(path);
    return f.open(QIODevice::ReadOnly) ? QString::fromUtf8(f.readAll()) : QString();
  }

 private slots:
  void teachesTheLinkedRobotThroughItsCameraStream() {
    QTemporaryDir dir;
    const QString log = dir.filePath("robot.log");
    QProcess robot;
    robot.start(env("CUBEDAGGER_SCOOP_SERVER_EXE"),
                {"--port", "0", "--camera-port", "0", "--log", log, "--seed", "4"});
    QVERIFY2(robot.waitForStarted(10000), qPrintable(robot.errorString()));
    QTRY_VERIFY_WITH_TIMEOUT(robot.canReadLine(), 20000);
    const QString ready = QString::fromUtf8(robot.readLine()).trimmed();
    const QRegularExpression re("^listening on ([0-9.]+):([0-9]+) camera (http://\\S+)$");
    const auto m = re.match(ready);
    QVERIFY2(m.hasMatch(), qPrintable(ready + robot.readAllStandardError()));

    QProcess studio;
    studio.start(env("CUBEDAGGER_STUDIO_EXE"), {"--offscreen",
                                                "--settings",
                                                dir.filePath("s.ini"),
                                                "--task",
                                                "scoop",
                                                "--robot",
                                                m.captured(1) + ":" + m.captured(2),
                                                "--camera",
                                                m.captured(3),
                                                "--teacher",
                                                "keyboard",
                                                "--episodes",
                                                "3",
                                                "--evaluate-every",
                                                "0",
                                                "--steps",
                                                "75",
                                                "--heads",
                                                "2",
                                                "--hidden",
                                                "32,32",
                                                "--rate",
                                                "30",
                                                "--timeout",
                                                "150"});
    QVERIFY(studio.waitForStarted(10000));
    // Once the robot tracks the stream, freeze the studio for a second.
    QTRY_VERIFY_WITH_TIMEOUT(read_file(log).contains("to=tracking"), 60000);
    QTest::qWait(1200);
    QCOMPARE(::kill(pid_t(studio.processId()), SIGSTOP), 0);
    QTest::qWait(1000);
    QCOMPARE(::kill(pid_t(studio.processId()), SIGCONT), 0);
    QVERIFY(studio.waitForFinished(150000));
    const QString out = QString::fromUtf8(studio.readAllStandardOutput());
    QVERIFY2(studio.exitCode() == 0, qPrintable(out + studio.readAllStandardError()));
    QCOMPARE(out.count(QRegularExpression("\\n[0-9]+ +teach +75 ")), 3);
    // The dataset holds the steps whose state came from the streamed camera frames.
    const auto rows = QRegularExpression("dataset ([0-9]+) rows").match(out);
    QVERIFY2(rows.hasMatch() && rows.captured(1).toInt() > 100, qPrintable(out));

    robot.terminate();
    QVERIFY(robot.waitForFinished(20000));
    const QString text = read_file(log);
    // Robot side: hold at 100 ms and stop at 500 ms after the last datagram (the rule is applied
    // every 2 ms; a loaded machine may wake the robot's thread a little late).
    // The freeze: a hold followed by a stop on the time-out (not by the end of the stream).
    const QRegularExpression state("event=state from=(\\w+) to=(\\w+) age_ms=([0-9.]+)");
    double hold_ms = -1, stop_ms = -1, last_hold_ms = -1;
    QString previous;
    for (auto it = state.globalMatch(text); it.hasNext();) {
      const auto s = it.next();
      if (s.captured(1) == "tracking" && s.captured(2) == "holding")
        last_hold_ms = s.captured(3).toDouble();
      if (previous == "holding" && s.captured(1) == "holding" && s.captured(2) == "stopped" &&
          s.captured(3).toDouble() > 400 && stop_ms < 0) {
        hold_ms = last_hold_ms;
        stop_ms = s.captured(3).toDouble();
      }
      previous = s.captured(2);
    }
    qInfo("robot side: hold after %.1f ms, stop after %.1f ms without a datagram", hold_ms,
          stop_ms);
    // Never early; late only by the robot thread's wake-up on a busy machine (the rule runs at
    // least every 2 ms).
    QVERIFY2(hold_ms >= 100 && hold_ms < 200, qPrintable(text.right(3000)));
    QVERIFY2(stop_ms >= 500 && stop_ms < 600, qPrintable(text.right(3000)));
    QVERIFY2(text.contains("event=episode index=0"), qPrintable(text.right(3000)));
    const auto summary = QRegularExpression(
                             "event=summary datagrams=([0-9]+) accepted=([0-9]+) "
                             "missing=[0-9]+ late=[0-9]+ duplicates=[0-9]+ "
                             "bad=([0-9]+) holds=([0-9]+) stops=([0-9]+)")
                             .match(text);
    QVERIFY2(summary.hasMatch(), qPrintable(text.right(2000)));
    QVERIFY(summary.captured(2).toInt() >= 3 * 75 - 10);
    QCOMPARE(summary.captured(3).toInt(), 0);
    QVERIFY(summary.captured(4).toInt() >= 1);
    QVERIFY(summary.captured(5).toInt() >= 1);
    QVERIFY2(text.contains("frames_streamed=") && !text.contains("frames_streamed=0 "),
             qPrintable(text.right(1000)));
    qInfo("%s", qPrintable(text.section('\n', -2).trimmed()));
  }
};

QTEST_MAIN(RealPathTest)
#include "test_real_path.moc"
