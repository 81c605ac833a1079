// An unattended session never hangs: the SpaceMouse teaches a pendulum session of
// cubedagger-studio --offscreen through a test double of spacenavd, which dies 2.5 s into the
// session (the reproduction). The studio says why it pauses at once, ends with exit code 1
// after --pause-wait seconds instead of waiting for the 30-minute --timeout, and the session file
// keeps the steps taught before the loss. The double serves libspnav's fixed socket path in a
// private /var/run (a mount namespace; skipped where the kernel allows none).

#include <QElapsedTimer>
#include <QProcess>
#include <QtTest>
#include <string>

#include "cubedagger/record/session_store.hpp"
#include "fake_spacenavd.hpp"
#include "unattended_run.hpp"

using namespace cubedagger;

namespace {
bool g_private_var_run = false;
std::string g_why;
}  // namespace

class UnattendedPauseTest : public QObject {
  Q_OBJECT
 private slots:
  void theTimeoutCoversTheSessionItRuns() {
    // A 30-episode protocol session (1800 steps, an evaluation every 5) lasts 36 min at 30 Hz:
    // the backstop is four times that, not the 30 min that ended such a session two thirds in.
    const auto parse = [](const QStringList& extra) {
      return studio::parse_options(QStringList{"cubedagger-studio", "--offscreen"} + extra);
    };
    const auto protocol = parse({"--episodes", "30", "--evaluate-every", "5"});
    QCOMPARE(studio::unattended_timeout_s(protocol, 1800), 4.0 * 36 * 1800 / 30.0);
    QCOMPARE(studio::unattended_timeout_s(parse({"--episodes", "2"}), 200), 1800.0);
    QCOMPARE(studio::unattended_timeout_s(parse({"--timeout", "5"}), 1800), 5.0);
    QCOMPARE(studio::unattended_timeout_s(parse({"--measure", "600"}), 1800), 1800.0);
  }

  void aLostTeacherEndsTheSessionAfterTheStatedWait() {
    if (!g_private_var_run)
      QSKIP(qPrintable("needs a private mount namespace: " + QString::fromStdString(g_why)));
    devices::testing::FakeSpacenavd daemon("/var/run/spnav.sock", {});
    daemon.start();
    QTemporaryDir dir;
    const QString file = dir.filePath("taught.cdsession");
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("XDG_CONFIG_HOME", dir.filePath("config"));
    p.setProcessEnvironment(env);
    p.start(qEnvironmentVariable("CUBEDAGGER_STUDIO_EXE"),
            {"--offscreen", "--settings", dir.filePath("s.ini"), "--task", "pendulum", "--teacher",
             "spacemouse", "--episodes", "1", "--steps", "240", "--heads", "4", "--hidden", "16,16",
             "--pause-wait", "3", "--record", file});
    QVERIFY(p.waitForStarted(10000));
    // The session runs (its header is out), then the daemon dies 2.5 s into it.
    QString out;
    QElapsedTimer clock;
    clock.start();
    while (!out.contains("unattended session") && clock.elapsed() < 60000) {
      p.waitForReadyRead(200);
      out += QString::fromUtf8(p.readAllStandardOutput());
    }
    QVERIFY2(out.contains("unattended session"), qPrintable(out + p.readAllStandardError()));
    QTest::qWait(2500);
    daemon.kill();
    clock.restart();
    // The reason, at once.
    QString err;
    while (!err.contains("waits for an operator") && clock.elapsed() < 5000) {
      p.waitForReadyRead(100);
      err += QString::fromUtf8(p.readAllStandardError());
    }
    const double said_after_s = double(clock.elapsed()) * 1e-3;
    QVERIFY2(err.contains("waits for an operator: teacher lost"), qPrintable(err));
    QVERIFY2(said_after_s < 2.0, qPrintable(QString::number(said_after_s)));
    // The end, after the stated wait and long before the timeout.
    QVERIFY(p.waitForFinished(30000));
    const double ended_after_s = double(clock.elapsed()) * 1e-3;
    out += QString::fromUtf8(p.readAllStandardOutput());
    err += QString::fromUtf8(p.readAllStandardError());
    QCOMPARE(p.exitStatus(), QProcess::NormalExit);
    QVERIFY2(p.exitCode() == 1, qPrintable(out + err));
    QVERIFY2(err.contains("nobody resumed the session within 3 s"), qPrintable(err));
    QVERIFY2(ended_after_s >= 3.0 && ended_after_s < 15.0,
             qPrintable(QString::number(ended_after_s)));
    // What was taught before the loss is in the file.
    record::SessionStore store(file.toStdString(), record::OpenMode::kReadOnly);
    QCOMPARE(store.verify(), std::string("ok"));
    QVERIFY(!store.episodes().empty());
    QVERIFY2(store.total_steps() > 10, qPrintable(QString::number(store.total_steps())));
  }
};

int main(int argc, char** argv) {
  // The private /var/run must be entered while the process has one thread: before Qt starts.
  std::string dir;
  g_private_var_run = devices::testing::enter_private_var_run(&dir, &g_why);
  QCoreApplication app(argc, argv);
  UnattendedPauseTest t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_unattended_pause.moc"
