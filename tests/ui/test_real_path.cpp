// The studio's real path end to end, as a user with a robot runs it: the simulated scooping robot
// serves in a process of its own behind the UDP robot link and streams its camera as MJPEG over
// HTTP; the studio (offscreen) teaches it a few episodes through the link, the camera stream
// (OpenCV), the encoder and the echo-state network. Halfway, the studio is frozen (SIGSTOP) for a
// second: the robot side must hold the last target 100 ms after the last datagram and stop
// safely at 500 ms, and go on when the commands come back. And the protective stop, sent by the
// studio's teaching loop over the link, stops the robot where it is (measured on the robot side).

#include <signal.h>

#include <QProcess>
#include <QRegularExpression>
#include <QtTest>

#include <QLabel>
#include <QLineEdit>

#include "cubedagger/devices/linked_robot.hpp"
#include "cubedagger/devices/robot_profile.hpp"
#include "cubedagger/scoop/scoop_robot.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/session_dialog.hpp"

namespace {

using namespace cubedagger;

// Asks for one fixed pose target (normalised), far from the home pose and from the middle of the
// range, so that a stop that sent either would show.
class FixedTargetExpert final : public Expert {
 public:
  explicit FixedTargetExpert(Vec target) : target_(std::move(target)) {}
  std::string name() const override { return "fixed target"; }
  void act(const VecF&, Vec& action) override { action = target_; }

 private:
  Vec target_;
};

}  // namespace

class RealPathTest : public QObject {
  Q_OBJECT
 private:
  static QString env(const char* name) { return qEnvironmentVariable(name); }

  static QString read_file(const QString& path) {
    QFile f(path);
    return f.open(QIODevice::ReadOnly) ? QString::fromUtf8(f.readAll()) : QString();
  }

  // A link key made for the test, beside its other files.
  static QString make_key(const QTemporaryDir& dir) {
    const QString path = dir.filePath("robot.key");
    devices::link::LinkKey::make_file(path.toStdString());
    return path;
  }

  // Starts the robot server; returns its "listening on" match (address, port, camera URL).
  static QRegularExpressionMatch start_robot(QProcess& robot, const QString& log,
                                             const QString& key, const QStringList& more = {}) {
    robot.start(env("CUBEDAGGER_SCOOP_SERVER_EXE"),
                QStringList{"--port", "0", "--camera-port", "0", "--log", log, "--seed", "4",
                            "--key-file", key} +
                    more);
    if (!robot.waitForStarted(10000)) return {};
    QElapsedTimer t;
    t.start();
    while (!robot.canReadLine() && t.elapsed() < 20000) QTest::qWait(20);
    const QString ready = QString::fromUtf8(robot.readLine()).trimmed();
    return QRegularExpression("^listening on ([0-9.]+):([0-9]+) camera (http://\\S+)$")
        .match(ready);
  }

  static std::array<double, 6> pose_of(const QString& line) {
    std::array<double, 6> p{};
    const auto m = QRegularExpression("pose=(\\S+)").match(line);
    const QStringList parts = m.captured(1).split(',');
    for (int i = 0; i < 6 && i < parts.size(); ++i) p[std::size_t(i)] = parts[i].toDouble();
    return p;
  }

  // The robot server of a test, with its log and its link key in the test's folder.
  struct RobotServer {
    explicit RobotServer(const QTemporaryDir& dir)
        : log(dir.filePath("robot.log")), key(make_key(dir)) {}
    // Starts it (with `more` options); true once it listens.
    bool start(const QStringList& more = {}) {
      ready = start_robot(process, log, key, more);
      return ready.hasMatch();
    }
    // Why it did not start.
    QString failure() { return process.errorString() + process.readAllStandardError(); }
    // Ends it as a user's Ctrl-C would; true once it exited.
    bool stop() {
      process.terminate();
      return process.waitForFinished(20000);
    }
    const QString log, key;
    QProcess process;
    QRegularExpressionMatch ready;  ///< its "listening on" line: address, port, camera URL
  };

 private slots:
  void teachesTheLinkedRobotThroughItsCameraStream() {
    QTemporaryDir dir;
    RobotServer robot(dir);
    QVERIFY2(robot.start(), qPrintable(robot.failure()));
    const QRegularExpressionMatch& m = robot.ready;

    QProcess studio;
    studio.start(env("CUBEDAGGER_STUDIO_EXE"), {"--offscreen",
                                                "--settings",
                                                dir.filePath("s.ini"),
                                                "--task",
                                                "scoop",
                                                "--robot",
                                                m.captured(1) + ":" + m.captured(2),
                                                "--key-file",
                                                robot.key,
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
    QTRY_VERIFY_WITH_TIMEOUT(read_file(robot.log).contains("to=tracking"), 60000);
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

    QVERIFY(robot.stop());
    const QString text = read_file(robot.log);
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
    // Until its first camera frame the studio holds (hold datagrams): the robot, with no target
    // yet, stands at its home pose (z 0.40 m) instead of moving to a target of zeros.
    const auto first_tracking =
        QRegularExpression("event=state from=\\w+ to=tracking .*pose=\\S+").match(text);
    QVERIFY2(first_tracking.hasMatch(), qPrintable(text.left(2000)));
    const double z = pose_of(first_tracking.captured(0))[2];
    QVERIFY2(std::abs(z - 0.40) < 0.01, qPrintable(text.left(2000)));
    const auto count = [&](const char* name) {
      const auto c = QRegularExpression(
                         QStringLiteral("event=summary .*\\b%1=([0-9]+)").arg(QLatin1String(name)))
                         .match(text);
      return c.hasMatch() ? c.captured(1).toInt() : -1;
    };
    QVERIFY2(count("accepted") >= 3 * 75 - 10, qPrintable(text.right(2000)));
    QCOMPARE(count("bad"), 0);
    QCOMPARE(count("unauthenticated"), 0);
    QVERIFY(count("holds") >= 1);
    QVERIFY(count("stops") >= 1);
    QVERIFY(count("reports") > 100);  // the measured pose went back at 30 Hz
    QVERIFY2(text.contains("frames_streamed=") && !text.contains("frames_streamed=0 "),
             qPrintable(text.right(1000)));
    qInfo("%s", qPrintable(text.section('\n', -2).trimmed()));
  }

  // The robot server reads its options with the project's parser: --help answers, a missing or
  // malformed option is refused with exit code 2 and a message naming it.
  void theServerRefusesBadOptions() {
    auto run = [](const QStringList& args, QString& out) {
      QProcess p;
      p.start(env("CUBEDAGGER_SCOOP_SERVER_EXE"), args);
      if (!p.waitForFinished(20000)) return -1;
      out = QString::fromUtf8(p.readAllStandardOutput() + p.readAllStandardError());
      return p.exitCode();
    };
    QString out;
    QCOMPARE(run({"--help"}, out), 0);
    QVERIFY2(out.contains("--camera-port") && out.contains("--hold-ms"), qPrintable(out));
    QCOMPARE(run({}, out), 2);
    QVERIFY2(out.contains("--port"), qPrintable(out));
    // No key: refused, naming the key option; --insecure only on the loopback.
    QCOMPARE(run({"--port", "0"}, out), 2);
    QVERIFY2(out.contains("no link key: give --key-file FILE"), qPrintable(out));
    QCOMPARE(run({"--port", "0", "--insecure", "--bind", "0.0.0.0"}, out), 2);
    QVERIFY2(out.contains("loopback only"), qPrintable(out));
    QCOMPARE(run({"--port", "seven"}, out), 2);
    QVERIFY2(out.contains("--port") && out.contains("seven"), qPrintable(out));
    QCOMPARE(run({"--port=0", "--insecure", "--hold-ms", "600"}, out), 2);
    QVERIFY2(out.contains("--hold-ms"), qPrintable(out));
    // The robot's limits: a profile that cannot be read, --limits of the wrong length, both.
    QCOMPARE(run({"--port", "0", "--insecure", "--profile", "/nonexistent/robot.json"}, out), 1);
    QVERIFY2(out.contains("cannot be read"), qPrintable(out));
    QCOMPARE(run({"--port", "0", "--insecure", "--limits", "1,2"}, out), 2);
    QVERIFY2(out.contains("--limits needs 12"), qPrintable(out));
    QCOMPARE(run({"--port", "0", "--insecure", "--limits", "0,0,0,0,0,0,1,1,1,1,1,1", "--profile",
                  "x.json"},
                 out),
             2);
    QVERIFY2(out.contains("exclude each other"), qPrintable(out));
    QCOMPARE(run({"--port", "0", "--insecure", "--colour", "red"}, out), 2);
    QVERIFY2(out.contains("--colour"), qPrintable(out));
  }

  // The studio's teaching loop drives the robot over the link to a pose far from home, then the
  // protective stop is pressed: the robot side must stop the torso where it is and keep it there,
  // not move it to the home pose or the middle of the range (which the action zero would be).
  void aProtectiveStopOverTheLinkHoldsTheRobotWhereItIs() {
    QTemporaryDir dir;
    RobotServer robot(dir);
    QVERIFY2(robot.start(), qPrintable(robot.failure()));
    const QRegularExpressionMatch& m = robot.ready;

    std::unique_ptr<session::TeachingLoop> loop;
    {
      scoop::ScoopRobot sim;
      devices::link::LinkedRobotConfig lc;
      lc.host = m.captured(1).toStdString();
      lc.port = m.captured(2).toInt();
      lc.key_file = robot.key.toStdString();
      lc.lower = sim.pose_lower();
      lc.upper = sim.pose_upper();
      VecF obs;
      sim.reset(0, obs);
      const Vec home = sim.target();
      for (int i = 0; i < 6; ++i) lc.home[std::size_t(i)] = home[i];
      Vec goal = sim.to_normalised(home);
      Vec far_pose = home;
      far_pose[0] = -0.3;  // m: home is at 0, the middle of the range at 0.4
      goal[0] = sim.to_normalised(far_pose)[0];
      session::SessionParts parts;
      auto linked = std::make_unique<devices::link::LinkedRobot>(lc);
      parts.environment_status = [r = linked.get()] { return r->status(); };
      parts.environment = std::move(linked);
      parts.teacher = std::make_unique<session::SimulatedExpertTeacher>(
          std::make_unique<FixedTargetExpert>(goal));
      parts.task_name = "scoop over the link";
      EngineConfig ec;
      ec.method = MethodConfig::by_name("EV1");  // the teacher acts at first
      ec.policy.heads = 2;
      ec.policy.hidden = {16, 16};
      session::LoopConfig lcfg;
      lcfg.rate_hz = 30;
      lcfg.realtime = false;
      lcfg.episode_steps = 100000;
      loop = std::make_unique<session::TeachingLoop>(std::move(parts), ec, lcfg);
    }
    loop->start();
    loop->post(session::Command::kStartEpisode);
    // Two seconds of driving: the torso reaches x = -0.3 m (rate limit 0.6 m/s).
    QTRY_VERIFY_WITH_TIMEOUT(loop->snapshot() && loop->snapshot()->episode_step > 60, 20000);
    // The link's health as the device panel shows it.
    const auto driving = loop->snapshot()->environment_status;
    QVERIFY2(driving.ok() && driving.message.find(": tracking, last datagram") != std::string::npos,
             driving.message.c_str());
    loop->protective_stop();
    QTRY_VERIFY_WITH_TIMEOUT(
        loop->snapshot()->protective_stop && loop->snapshot()->hold == session::HoldReason::kStop,
        5000);
    QTest::qWait(1500);  // stopped for 1.5 s, the loop still ticking (stop datagrams)
    QVERIFY(loop->snapshot()->protective_stop);
    const auto stopped = loop->snapshot()->environment_status;
    QVERIFY2(stopped.message.find("PROTECTIVE STOP sent") != std::string::npos,
             stopped.message.c_str());
    qInfo("device panel, Robot: %s", stopped.message.c_str());
    loop->stop();
    loop.reset();  // the link's end of stream
    QTest::qWait(300);
    QVERIFY(robot.stop());
    const QString text = read_file(robot.log);

    QString stop_line, summary_line;
    bool tracked_after_stop = false;
    for (const QString& line : text.split('\n')) {
      if (line.contains("event=state") && line.contains("to=protective-stop") &&
          stop_line.isEmpty())
        stop_line = line;
      if (!stop_line.isEmpty() && line.contains("to=tracking")) tracked_after_stop = true;
      if (line.contains("event=summary")) summary_line = line;
    }
    QVERIFY2(!stop_line.isEmpty(), qPrintable("no protective stop reached the robot:\n" + text));
    QVERIFY2(!summary_line.isEmpty(), qPrintable(text.right(2000)));
    QVERIFY2(!tracked_after_stop, qPrintable(text.right(2000)));
    const auto at_stop = pose_of(stop_line), at_end = pose_of(summary_line);
    qInfo("robot side: x %.4f m at the stop, %.4f m 1.8 s later (home 0, middle 0.4)", at_stop[0],
          at_end[0]);
    QVERIFY2(at_stop[0] < -0.25, qPrintable(stop_line + text.left(3000)));  // it had arrived
    for (int i = 0; i < 3; ++i)
      QVERIFY2(std::abs(at_end[std::size_t(i)] - at_stop[std::size_t(i)]) < 0.02,
               qPrintable(stop_line + "\n" + summary_line));
    QVERIFY2(at_end[0] < -0.25, qPrintable(summary_line));
  }

  // The robot's state back: the scoop server reports its measured pose and state at 30 Hz; the
  // studio's robot observes the measured pose when asked, shows the state, starts after a stop
  // from where the robot is, releases the latched stop, and goes home only when asked.
  void theRobotReportsItsStateAndTheStopLatchesUntilReleased() {
    QTemporaryDir dir;
    RobotServer robot(dir);
    // Both ends read the robot's profile: the server enforces its box, step and speeds, the
    // studio keeps its targets within them.
    const QString profile_path = env("CUBEDAGGER_PROFILE_DIR") + "/scoop-sim.json";
    const auto profile = devices::link::RobotProfile::load(profile_path.toStdString());
    QVERIFY2(robot.start({"--profile", profile_path}), qPrintable(robot.failure()));
    const QRegularExpressionMatch& m = robot.ready;
    scoop::ScoopRobot sim;
    devices::link::LinkedRobotConfig lc;
    lc.workspace = profile.workspace;
    lc.max_step = profile.max_step;
    lc.host = m.captured(1).toStdString();
    lc.port = m.captured(2).toInt();
    lc.key_file = robot.key.toStdString();
    lc.lower = sim.pose_lower();
    lc.upper = sim.pose_upper();
    lc.observe_measured = true;
    VecF obs;
    sim.reset(0, obs);
    const Vec home = sim.target();
    for (int i = 0; i < 6; ++i) lc.home[std::size_t(i)] = home[i];
    devices::link::LinkedRobot linked(lc);
    Vec goal = sim.to_normalised(home);
    Vec far_pose = home;
    far_pose[0] = -0.3;
    goal[0] = sim.to_normalised(far_pose)[0];
    const Vec none = Vec::Zero(6);
    auto tick = [] { QTest::qWait(33); };
    auto x = [&] { return linked.report() ? linked.report()->packet.pose[0] : 99.0; };
    // Until the robot answers, the studio holds.
    for (int i = 0; i < 60 && !linked.report(); ++i) {
      linked.hold(HoldKind::kHold, none, obs);
      tick();
    }
    QVERIFY2(linked.report().has_value(), linked.status().message.c_str());
    linked.reset(0, obs);
    std::vector<double> delay_ms;
    for (int i = 0; i < 60; ++i) {
      linked.step(goal, obs);
      const auto r = linked.report();
      delay_ms.push_back(double(r->received_ns - r->packet.stamp_ns) * 1e-6);
      tick();
    }
    // The measured pose came back and is the observation (normalised).
    QVERIFY2(x() < -0.25, linked.status().message.c_str());
    const auto r = linked.report();
    QCOMPARE(r->packet.state, devices::link::RobotState::kTracking);
    QVERIFY(std::abs(obs[0] - float(sim.to_normalised(far_pose)[0])) < 0.05f);
    std::sort(delay_ms.begin(), delay_ms.end());
    qInfo("robot's state to the studio: median %.3f ms, max %.3f ms", delay_ms[30],
          delay_ms.back());
    QVERIFY(delay_ms[30] < 1000.0 * lc.control_period_s);  // within one control period
    QVERIFY2(linked.status().message.find("robot reports following at x -0.") != std::string::npos,
             linked.status().message.c_str());
    // The protective stop latches on the robot: a restarted studio's targets do not move it.
    for (int i = 0; i < 10; ++i) {
      linked.hold(HoldKind::kStop, none, obs);
      tick();
    }
    QVERIFY2(linked.status().message.find("PROTECTIVE STOP latched") != std::string::npos,
             linked.status().message.c_str());
    const double x_stop = x();
    // The next episode starts where the robot is, not at home; the release goes out first.
    linked.reset(0, obs);
    QVERIFY(std::abs(obs[0] - float(sim.to_normalised(far_pose)[0])) < 0.05f);
    for (int i = 0; i < 10; ++i) {
      linked.hold(HoldKind::kHold, none, obs);
      tick();
    }
    QVERIFY2(linked.report()->packet.state != devices::link::RobotState::kProtectiveStop,
             linked.status().message.c_str());
    QVERIFY2(std::abs(x() - x_stop) < 0.02, linked.status().message.c_str());
    // Home only when asked: the robot moves there while the studio holds.
    linked.request_home();
    for (int i = 0; i < 150 && linked.moving_home(); ++i) {
      linked.hold(HoldKind::kHold, none, obs);
      tick();
    }
    QVERIFY(!linked.moving_home());
    QTest::qWait(500);
    QVERIFY2(std::abs(x() - home[0]) < 0.02, linked.status().message.c_str());
    // The stop latches on the robot: a restarted studio's targets (a new session with the key)
    // do not move it; only a release would.
    for (int i = 0; i < 5; ++i) {
      linked.hold(HoldKind::kStop, none, obs);
      tick();
    }
    {
      devices::link::RobotLinkSender other(lc.host, std::uint16_t(lc.port),
                                           devices::link::LinkKey::load(lc.key_file));
      QVERIFY(other.wait_for_robot(5.0));
      for (int i = 0; i < 20; ++i) {
        other.send({home[0] - 0.005 * i, home[1], home[2], home[3], home[4], home[5]});
        tick();
      }
      QCOMPARE(other.report()->packet.follows, other.session());
      QCOMPARE(other.report()->packet.state, devices::link::RobotState::kProtectiveStop);
    }
    QVERIFY2(std::abs(x() - home[0]) < 0.02, linked.status().message.c_str());
    QVERIFY(robot.stop());
    const QString text = read_file(robot.log);
    QVERIFY2(text.contains("event=release"), qPrintable(text.right(2000)));
    QVERIFY2(text.contains(QRegularExpression("event=summary .* sessions=2 ")),
             qPrintable(text.right(2000)));
    QVERIFY2(text.contains(QRegularExpression("event=summary .* invalid=0 ")),
             qPrintable(text.right(2000)));
  }

  // The session dialog shows what the robot's profile says, or why it cannot be used, and keeps
  // the link's key file and pose source.
  void theSessionDialogShowsTheRobotProfile() {
    ui::SessionSettings s;
    s.task = "scoop";
    s.robot = "127.0.0.1:7700";
    s.robot_key = "/home/op/robot.key";
    s.robot_pose = "measured";
    s.robot_profile = env("CUBEDAGGER_PROFILE_DIR") + "/scoop-sim.json";
    ui::SessionDialog d(s, {"scoop"}, {"keyboard"});
    const auto* text = d.findChild<QLabel*>("robotProfileText");
    QVERIFY(text);
    QVERIFY2(text->text().contains("largest step: 0.05 0.05 0.05 m") &&
                 text->text().contains("home: 0 0 0.4 m"),
             qPrintable(text->text()));
    QCOMPARE(d.settings().robot_profile, s.robot_profile);
    QCOMPARE(d.settings().robot_key, s.robot_key);
    QCOMPARE(d.settings().robot_pose, QStringLiteral("measured"));
    d.findChild<QLineEdit*>("robotProfile")->setText("/nonexistent/robot.json");
    QVERIFY2(text->text().contains("cannot be read"), qPrintable(text->text()));
  }
};

QTEST_MAIN(RealPathTest)
#include "test_real_path.moc"
