// The SpaceMouse settings screen, offscreen: a value edited and saved reaches the settings file
// (the one the studio's spacemouse teacher reads) and comes back when the screen is opened again;
// a bad mapping or a malformed file is refused with a message and the file untouched; the live
// preview follows the events a spacenavd sends through the real SpaceMouse reader (the fake
// spacenavd of the device tests, in a private mount namespace; skipped where the kernel refuses
// one), shaped by the settings being edited, and shows a released deadman.

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QPushButton>
#include <QtTest>
#include <fstream>
#include <memory>
#include <sstream>

#include "cubedagger/devices/spacemouse.hpp"
#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/session_settings.hpp"
#include "cubedagger/ui/spacemouse_dialog.hpp"
#include "fake_spacenavd.hpp"
#include "studio_factory.hpp"

using namespace cubedagger;
using cubedagger::ui::RawSpaceMouseInput;
using cubedagger::ui::SpaceMouseDialog;

namespace {

bool g_private_var_run = false;
std::string g_why;

std::string read_text(const QString& path) {
  std::ifstream f(path.toStdString());
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

class SpaceMouseSettingsTest : public QObject {
  Q_OBJECT
 private slots:
  void editsSaveAndComeBack() {
    QTemporaryDir dir;
    const QString path = dir.filePath("cfg/spacemouse.ini");
    {
      SpaceMouseDialog d(path, {});
      QCOMPARE(d.config().to_text(), devices::SpaceMouseConfig{}.to_text());  // no file: defaults
      d.findChild<QDoubleSpinBox*>("deadZone")->setValue(0.2);
      d.findChild<QCheckBox*>("invert_y")->setChecked(true);
      d.findChild<QComboBox*>("axis_x")->setCurrentIndex(1);  // x reads the device's y ...
      d.findChild<QComboBox*>("axis_y")->setCurrentIndex(0);  // ... and y its x
      d.findChild<QDoubleSpinBox*>("scale_rz")->setValue(2.5);
      d.findChild<QDoubleSpinBox*>("speed_z")->setValue(1.5);
      d.findChild<QComboBox*>("deadmanButton")->setCurrentIndex(3);  // button 2
      d.findChild<QPushButton*>("saveButton")->click();
      QCOMPARE(d.result(), int(QDialog::Accepted));
    }
    // The file holds them, as the studio's teacher reads it.
    const devices::SpaceMouseConfig c = devices::SpaceMouseConfig::load(path.toStdString());
    QCOMPARE(c.dead_zone, 0.2);
    QCOMPARE(c.sign[1], -1.0);
    QCOMPARE(c.axis_map[0], 1);
    QCOMPARE(c.axis_map[1], 0);
    QCOMPARE(c.scale[5], 2.5);
    QCOMPARE(c.speed[2], 1.5);
    QCOMPARE(c.deadman_button, 2);
    // Opened again, the screen shows them.
    SpaceMouseDialog again(path, {});
    QCOMPARE(again.findChild<QDoubleSpinBox*>("deadZone")->value(), 0.2);
    QVERIFY(again.findChild<QCheckBox*>("invert_y")->isChecked());
    QCOMPARE(again.findChild<QComboBox*>("axis_x")->currentText(), QString("y"));
    QCOMPARE(again.findChild<QDoubleSpinBox*>("speed_z")->value(), 1.5);
    QCOMPARE(again.findChild<QComboBox*>("deadmanButton")->currentIndex(), 3);
    QCOMPARE(again.config().to_text(), c.to_text());
  }

  void aBadMappingIsNotSaved() {
    QTemporaryDir dir;
    const QString path = dir.filePath("spacemouse.ini");
    devices::SpaceMouseConfig{}.save(path.toStdString());
    const std::string before = read_text(path);
    SpaceMouseDialog d(path, {});
    d.findChild<QComboBox*>("axis_z")->setCurrentIndex(0);  // two outputs read the device's x
    QString error;
    QVERIFY(!d.save(&error));
    QVERIFY2(error.contains("axis"), qPrintable(error));
    QVERIFY(d.findChild<QLabel*>("settingsMessage")->text().startsWith("Not saved"));
    QCOMPARE(read_text(path), before);
  }

  void aMalformedFileIsNamedAndLeftAlone() {
    QTemporaryDir dir;
    const QString path = dir.filePath("spacemouse.ini");
    {
      std::ofstream f(path.toStdString());
      f << "dead_zone = lots\n";
    }
    SpaceMouseDialog d(path, {});
    const QString msg = d.findChild<QLabel*>("settingsMessage")->text();
    QVERIFY2(msg.contains("defaults") && msg.contains("dead_zone"), qPrintable(msg));
    QCOMPARE(read_text(path), std::string("dead_zone = lots\n"));
  }

  void thePreviewFollowsThePuck() {
    if (!g_private_var_run)
      QSKIP(qPrintable("needs a private mount namespace: " + QString::fromStdString(g_why)));
    devices::testing::FakeSpacenavd daemon("/var/run/spnav.sock", {});
    daemon.start();
    auto mouse = std::make_shared<devices::SpaceMouse>();
    mouse->start();
    QTRY_VERIFY_WITH_TIMEOUT(mouse->status().ok(), 5000);
    auto source = [mouse] {
      RawSpaceMouseInput in;
      const devices::InputState s = mouse->latest();
      in.connected = s.connected;
      in.buttons = s.buttons;
      in.raw = mouse->raw_axes();
      in.status = mouse->status();
      return in;
    };
    QTemporaryDir dir;
    SpaceMouseDialog d(dir.filePath("spacemouse.ini"), source);
    d.findChild<QDoubleSpinBox*>("deadZone")->setValue(0.2);
    d.findChild<QComboBox*>("axis_x")->setCurrentIndex(1);  // x reads the device's y
    // Half-way through a swap two outputs read the same axis: the preview says so and reads zero.
    d.refresh_preview();
    QVERIFY(d.findChild<QLabel*>("settingsMessage")->text().startsWith("Not valid yet"));
    d.findChild<QComboBox*>("axis_y")->setCurrentIndex(0);  // ... and y the device's x
    d.findChild<QCheckBox*>("invert_rz")->setChecked(true);
    d.show();
    // The puck pushed along the device's y to half of full scale, and twisted.
    daemon.send_motion({0, 175, 0, 0, 0, 350});
    QTRY_VERIFY2_WITH_TIMEOUT(std::abs(d.preview().axes[0] - 0.375) < 1e-9,
                              qPrintable(d.findChild<QLabel*>("rawCounts")->text() + " | " +
                                         d.findChild<QLabel*>("previewStatus")->text() + " | " +
                                         QString::number(d.preview().axes[0])),
                              3000);                      // (0.5-0.2)/0.8
    QCOMPARE(d.preview().axes[1], 0.0);                   // y reads the device's x: still
    QVERIFY(std::abs(d.preview().axes[5] + 1.0) < 1e-9);  // inverted
    // An edit shows at once on the same puck position.
    d.findChild<QDoubleSpinBox*>("deadZone")->setValue(0.0);
    QTRY_VERIFY_WITH_TIMEOUT(std::abs(d.preview().axes[0] - 0.5) < 1e-9, 3000);
    // A deadman configured and not held: the preview reads zero and says why.
    d.findChild<QComboBox*>("deadmanButton")->setCurrentIndex(2);  // button 1
    QTRY_VERIFY_WITH_TIMEOUT(d.preview().axes[0] == 0.0, 3000);
    QVERIFY(d.findChild<QLabel*>("previewStatus")->text().contains("deadman released"));
    daemon.send_button(1, true);
    QTRY_VERIFY_WITH_TIMEOUT(std::abs(d.preview().axes[0] - 0.5) < 1e-9, 3000);
    // The picture of the screen for the docs (docs/img/spacemouse_settings.png is taken from this
    // test run under Xvfb).
    d.refresh_preview();
    d.grab().save(QStringLiteral(CUBEDAGGER_TEST_OUTPUT_DIR) + "/spacemouse_settings.png");
    mouse->stop();
  }

  // With the scooping robot's rate actions the deflection is the label: the settings' rate speed
  // (units per second) scales it against the robot's speed limit (x: 0.6 m/s over a half-range
  // of 1 m, 0.6 units/s), so that a full deflection at 0.3 units/s is the label 0.5. It used to
  // be ignored (a full deflection was 1, the limit).
  void theRateSpeedAppliesWithTheScoopRobotsRateActions() {
    if (!g_private_var_run)
      QSKIP(qPrintable("needs a private mount namespace: " + QString::fromStdString(g_why)));
    QTemporaryDir dir;
    qputenv("XDG_CONFIG_HOME", dir.path().toUtf8());
    devices::SpaceMouseConfig c;
    c.speed = {0.3, 0.3, 0.3, 0.3, 0.3, 0.3};
    c.save(devices::default_spacemouse_config_path());
    devices::testing::FakeSpacenavd daemon("/var/run/spnav.sock", {});
    daemon.start();
    studio::StudioFactory factory;
    factory.set_scene_fps(0);
    ui::SessionSettings s;
    s.task = QStringLiteral("scoop");
    s.apply_task_defaults();
    s.apply_method_defaults();
    QCOMPARE(s.action, QStringLiteral("rate"));
    s.method = QStringLiteral("BC");
    s.teacher = QStringLiteral("spacemouse");
    s.heads = 2;
    s.hidden = QStringLiteral("16,16");
    auto loop = factory.create(s, nullptr);
    loop->start();
    QTRY_VERIFY_WITH_TIMEOUT(loop->snapshot()->teacher_status.ok(), 5000);
    loop->post(session::Command::kStartEpisode);
    daemon.send_motion({350, 0, 0, 0, 0, 0});  // x at full scale
    QTRY_VERIFY_WITH_TIMEOUT(loop->snapshot()->has_record && loop->snapshot()->record.has_expert &&
                                 loop->snapshot()->record.expert_action[0] > 0.1,
                             20000);
    const auto snap = loop->snapshot();
    QVERIFY2(std::abs(snap->record.expert_action[0] - 0.5) < 1e-9,
             qPrintable(QString::number(snap->record.expert_action[0])));
    QCOMPARE(snap->record.expert_action[1], 0.0);
    loop->stop();
    factory.session_stopped(*loop);
    loop.reset();
    factory.session_closed();
    qunsetenv("XDG_CONFIG_HOME");
  }
};

int main(int argc, char** argv) {
  // The private /var/run must be entered while the process has one thread: before Qt starts.
  std::string dir;
  g_private_var_run = devices::testing::enter_private_var_run(&dir, &g_why);
  QApplication app(argc, argv);
  SpaceMouseSettingsTest t;
  return QTest::qExec(&t, argc, argv);
}

#include "test_spacemouse_settings.moc"
