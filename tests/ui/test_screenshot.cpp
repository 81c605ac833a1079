// Under a real X server (Xvfb): PNGs of the main window during a session and of the session
// dialog on the scooping robot's defaults, checked for content.

#include <QComboBox>
#include <QLabel>
#include <QtTest>

#include "cubedagger/ui/main_window.hpp"
#include "cubedagger/ui/session_dialog.hpp"
#include "cubedagger/ui/weight_bars.hpp"
#include "studio_factory.hpp"
#include "test_support.hpp"

using namespace cubedagger;

class ScreenshotTest : public QObject {
  Q_OBJECT
 private slots:
  void windowDuringASession() {
    QVERIFY2(QGuiApplication::platformName() == "xcb", qPrintable(QGuiApplication::platformName()));
    QTemporaryDir dir;
    QSettings store(dir.filePath("s.ini"), QSettings::IniFormat);
    studio::StudioFactory factory;
    ui::MainWindow window(factory, store);
    window.resize(1500, 900);
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    auto s = test::small_pendulum();
    s.rate_hz = 30;
    s.episode_steps = 200;
    QVERIFY(window.start_session(s));
    window.start_episode();
    const QString out = QStringLiteral(CUBEDAGGER_TEST_OUTPUT_DIR "/screenshots");
    QVERIFY(QDir().mkpath(out));
    QStringList files;
    for (int i = 0; i < 3; ++i) {
      QTest::qWait(1000);
      const QImage shot = window.grab().toImage();
      const QString path = QStringLiteral("%1/studio_%2.png").arg(out).arg(i);
      QVERIFY(shot.save(path));
      files << path;
    }
    // The last one shows a session in progress: many colours (plots, feed), and the banner's
    // orange (expert) or blue (agents) in the weight bars.
    const QImage img(files.last());
    QCOMPARE(img.size(), window.grab().size());
    QSet<QRgb> colours;
    for (int y = 0; y < img.height(); y += 3) {
      for (int x = 0; x < img.width(); x += 3) colours.insert(img.pixel(x, y));
    }
    QVERIFY2(colours.size() > 200, qPrintable(QString::number(colours.size())));
    QWidget* bars = window.weight_bars();
    const QImage b = bars->grab().toImage();
    const QColor banner = b.pixelColor(b.width() / 2, 8);
    QVERIFY2(banner.red() > 150 || banner.blue() > 120, qPrintable(banner.name()));
    QVERIFY(window.history().size() > 10);
    qInfo("screenshots in %s", qPrintable(out));
  }

  void sessionDialogOnTheScoopingRobot() {
    studio::StudioFactory factory;
    if (!factory.tasks().contains("scoop")) QSKIP("this build has no scooping robot");
    ui::SessionDialog d(test::small_pendulum(), factory.tasks(), factory.teachers());
    d.findChild<QComboBox*>("task")->setCurrentText("scoop");
    d.restore_defaults();
    d.show();
    QVERIFY(QTest::qWaitForWindowExposed(&d));
    const QString out = QStringLiteral(CUBEDAGGER_TEST_OUTPUT_DIR "/screenshots");
    QVERIFY(QDir().mkpath(out));
    const QImage shot = d.grab().toImage();
    QVERIFY(shot.save(out + "/session_dialog_scoop.png"));
    // The departures are drawn marked, in their amber.
    auto* note = d.findChild<QLabel*>("actionNote");
    QVERIFY(note && note->text().startsWith("departure"));
    const QImage n = note->grab().toImage();
    bool amber = false;
    for (int y = 0; y < n.height() && !amber; ++y)
      for (int x = 0; x < n.width() && !amber; ++x) {
        const QColor c = n.pixelColor(x, y);
        amber = c.red() > 140 && c.green() > 60 && c.green() < 130 && c.blue() < 60;
      }
    QVERIFY(amber);
  }
};

QTEST_MAIN(ScreenshotTest)
#include "test_screenshot.moc"
