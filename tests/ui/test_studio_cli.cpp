// The cubedagger-studio program itself: an unattended offscreen session runs to its end and
// prints a summary; bad options fail with a message that names them.

#include <QLockFile>
#include <QProcess>
#include <QSettings>
#include <QtTest>

class StudioCliTest : public QObject {
  Q_OBJECT
 private:
  QString exe() const { return qEnvironmentVariable("CUBEDAGGER_STUDIO_EXE"); }

  // The options of a short unattended offscreen session of `task`, its settings in `dir`:
  // `episodes` episodes of `steps` steps, no evaluation, free running, a policy of `heads` heads
  // of `hidden` units.
  static QStringList short_session(const QTemporaryDir& dir, const QString& task, int episodes,
                                   int steps, int heads, const QString& hidden) {
    return {"--offscreen",
            "--settings",
            dir.filePath("s.ini"),
            "--task",
            task,
            "--episodes",
            QString::number(episodes),
            "--evaluate-every",
            "0",
            "--rate",
            "0",
            "--steps",
            QString::number(steps),
            "--heads",
            QString::number(heads),
            "--hidden",
            hidden};
  }

 private slots:
  void offscreenSessionPrintsASummary() {
    QTemporaryDir dir;
    QProcess p;
    p.start(exe(), {"--offscreen",
                    "--settings",
                    dir.filePath("s.ini"),
                    "--task",
                    "pendulum",
                    "--episodes",
                    "2",
                    "--evaluate-every",
                    "2",
                    "--rate",
                    "0",
                    "--steps",
                    "50",
                    "--heads",
                    "4",
                    "--hidden",
                    "16,16",
                    "--screenshot",
                    dir.filePath("shots"),
                    "--screenshot-every",
                    "0.2"});
    QVERIFY(p.waitForFinished(90000));
    const QString out = QString::fromUtf8(p.readAllStandardOutput());
    QVERIFY2(p.exitCode() == 0, qPrintable(out + p.readAllStandardError()));
    QVERIFY2(
        out.contains("task pendulum, method C3, teacher expert, the paper's learning settings"),
        qPrintable(out));
    QCOMPARE(out.count(QRegularExpression("\\n[0-9]+ +teach +50 ")), 2);
    QCOMPARE(out.count(QRegularExpression("\\n[0-9]+ +eval +50 ")), 1);
    QVERIFY(out.contains("loop jitter: p50"));
    QVERIFY(out.contains("GUI thread CPU"));
    QVERIFY(!QDir(dir.filePath("shots")).entryList({"*.png"}).isEmpty());
  }

  void recordsTheSession() {
    QTemporaryDir dir;
    const QString file = dir.filePath("session.cdsession");
    QProcess p;
    p.start(exe(), short_session(dir, "pendulum", 1, 30, 4, "8") + QStringList{"--record", file});
    QVERIFY(p.waitForFinished(90000));
    QVERIFY2(p.exitCode() == 0, qPrintable(p.readAllStandardOutput() + p.readAllStandardError()));
    QVERIFY2(QFileInfo(file).size() > 30 * 100,
             qPrintable(QString::number(QFileInfo(file).size())));
  }

  void aLockstepSessionStartsFromTheDefaultsNotTheSavedSettings() {
    // The session dialog saved 7 steps per episode; an unattended run takes them, a lockstep
    // run (a scoop-study trial: one command line, one session) does not.
    QTemporaryDir dir;
    const QString ini = dir.filePath("s.ini");
    {
      QSettings saved(ini, QSettings::IniFormat);
      saved.setValue("session/task", "pendulum");
      saved.setValue("session/episode_steps", 7);
    }
    auto steps_said = [&](const QStringList& extra) {
      QProcess p;
      p.start(exe(),
              QStringList{"--offscreen", "--settings", ini, "--task", "pendulum", "--episodes", "1",
                          "--rate", "0", "--heads", "2", "--hidden", "8"} +
                  extra);
      if (!p.waitForFinished(90000)) return QStringLiteral("timeout");
      const QString out = QString::fromUtf8(p.readAllStandardOutput());
      const QRegularExpressionMatch m = QRegularExpression("([0-9]+) steps per episode").match(out);
      return m.hasMatch() ? m.captured(1) : out + p.readAllStandardError();
    };
    QCOMPARE(steps_said({}), QStringLiteral("7"));
    QCOMPARE(steps_said({"--lockstep"}), QStringLiteral("200"));
  }

  void helpAndVersionNeedNoDisplay() {
    // No display and Qt's X11 platform asked for: a GUI start would abort, --help must not.
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.remove("DISPLAY");
    env.remove("WAYLAND_DISPLAY");
    env.insert("QT_QPA_PLATFORM", "xcb");
    QProcess p;
    p.setProcessEnvironment(env);
    p.start(exe(), {"--help"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 0);
    const QString help = QString::fromUtf8(p.readAllStandardOutput());
    QVERIFY2(help.contains("--task <NAME>") && help.contains("--measure"), qPrintable(help));
    p.start(exe(), {"--version"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 0);
    QVERIFY(QString(p.readAllStandardOutput()).startsWith("cubedagger-studio "));
    p.start(exe(), {"--frobnicate"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 2);
  }

  void optionsTakeTheirValueAfterAnEqualsSign() {
    QTemporaryDir dir;
    QProcess p;
    p.start(exe(),
            {"--offscreen", "--settings=" + dir.filePath("s.ini"), "--task=pusher", "--episodes=1",
             "--evaluate-every=0", "--rate=0", "--steps=20", "--heads=2", "--hidden=8"});
    QVERIFY(p.waitForFinished(90000));
    const QString out = QString::fromUtf8(p.readAllStandardOutput());
    QVERIFY2(p.exitCode() == 0, qPrintable(out + p.readAllStandardError()));
    QVERIFY2(out.contains("task pusher"), qPrintable(out));
  }

  // Under a locale with a decimal comma (QApplication sets the process's locale from the
  // environment before the options are read the second time), "0.5" is still one half.
  void numbersReadTheSameUnderAGermanLocale() {
    QTemporaryDir dir;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("LC_ALL", "de_DE.UTF-8");
    QProcess p;
    p.setProcessEnvironment(env);
    p.start(exe(), short_session(dir, "pendulum", 1, 20, 2, "8") +
                       QStringList{"--nll-beta", "0.5", "--screenshot-every", "0.5"});
    QVERIFY(p.waitForFinished(90000));
    const QString out = QString::fromUtf8(p.readAllStandardOutput());
    QVERIFY2(p.exitCode() == 0, qPrintable(out + p.readAllStandardError()));
    QVERIFY2(out.contains("beta-NLL 0.5"), qPrintable(out));
  }

  void aSecondStudioOnTheSameSettingsIsRefused() {
    QTemporaryDir dir;
    const QString settings = dir.filePath("s.ini");
    QLockFile first(settings + ".instance");  // as a running studio holds it
    QVERIFY(first.tryLock());
    QProcess p;
    p.start(exe(), {"--offscreen", "--settings", settings, "--task", "pendulum"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 1);
    const QString err = QString::fromUtf8(p.readAllStandardError());
    QVERIFY2(err.contains("another CubeDAgger Studio") && err.contains("--settings"),
             qPrintable(err));
  }

  void aGuiSessionResumesFromTheCommandLine() {
    QTemporaryDir dir;
    const QString file = dir.filePath("gui.cdsession");
    QProcess p;
    p.start(exe(), short_session(dir, "pendulum", 2, 40, 4, "8") +
                       QStringList{"--method", "C3", "--seed", "3", "--record", file});
    QVERIFY(p.waitForFinished(90000));
    QVERIFY2(p.exitCode() == 0, qPrintable(p.readAllStandardOutput() + p.readAllStandardError()));
    const QString cli = qEnvironmentVariable("CUBEDAGGER_CLI_EXE");
    if (cli.isEmpty()) QSKIP("the command-line program is not part of this build");
    p.start(cli,
            {"run", "--resume", file, "--episodes", "3", "--quiet", "--out", dir.filePath("run")});
    QVERIFY(p.waitForFinished(120000));
    const QString out = QString::fromUtf8(p.readAllStandardOutput() + p.readAllStandardError());
    QVERIFY2(p.exitCode() == 0, qPrintable(out));
    QVERIFY2(out.contains("resumed") && out.contains("80 dataset rows"), qPrintable(out));
  }

  void theScoopingRobotsLearningSettingsAreOptions() {
    // Its defaults are the marked departures; each can be set back to the paper's.
    for (const bool papers : {false, true}) {
      QTemporaryDir dir;
      QStringList args = short_session(dir, "scoop", 1, 30, 2, "8") << "--scene-fps"
                                                                    << "0";
      if (papers)
        args << "--action"
             << "target"
             << "--nll-beta"
             << "0"
             << "--epochs"
             << "1";
      QProcess p;
      p.start(exe(), args);
      QVERIFY(p.waitForFinished(120000));
      const QString out = QString::fromUtf8(p.readAllStandardOutput());
      const QString err = QString::fromUtf8(p.readAllStandardError());
      if (p.exitCode() != 0 && err.contains("no scooping robot"))
        QSKIP("this build has no scooping robot");
      QVERIFY2(p.exitCode() == 0, qPrintable(out + err));
      // Every departure the session's engine uses; with the paper's three the protocol's
      // AdaTerm bias correction remains one (the command line does not offer it).
      QVERIFY2(out.contains(papers ? "teacher expert, adaptive bias correction (departures from "
                                     "the paper)"
                                   : "teacher expert, rate actions, beta-NLL 1, 10 passes per "
                                     "episode, sigma_bar 1, adaptive bias correction (departures "
                                     "from the paper)"),
               qPrintable(out));
      QCOMPARE(out.count(QRegularExpression("\\n[0-9]+ +teach +30 ")), 1);
    }
  }

  void badOptionsNameTheProblem() {
    QProcess p;
    p.start(exe(), {"--offscreen", "--episodes", "many"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 2);
    QVERIFY(QString(p.readAllStandardError()).contains("--episodes many"));
    p.start(exe(), {"--offscreen", "--frobnicate"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 2);
    QVERIFY(QString(p.readAllStandardError()).contains("unknown option '--frobnicate'"));
    QTemporaryDir dir;
    p.start(exe(), {"--offscreen", "--settings", dir.filePath("s.ini"), "--task", "nowhere"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 1);
    QVERIFY(QString(p.readAllStandardError()).contains("nowhere"));
    p.start(exe(), {"--offscreen", "--nll-beta", "2"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 2);
    QVERIFY(QString(p.readAllStandardError()).contains("--nll-beta 2"));
    p.start(exe(), {"--offscreen", "--settings", dir.filePath("s.ini"), "--task", "pendulum",
                    "--action", "sideways"});
    QVERIFY(p.waitForFinished(20000));
    QCOMPARE(p.exitCode(), 1);
    QVERIFY(QString(p.readAllStandardError()).contains("action space 'sideways'"));
  }
};

QTEST_MAIN(StudioCliTest)
#include "test_studio_cli.moc"
