// cubedagger-studio: the operator GUI for teaching sessions.

#include <QApplication>
#include <QDir>
#include <QFileInfo>
#include <QLockFile>
#include <QMessageBox>
#include <QSettings>
#include <QStyleFactory>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "replay_command.hpp"
#include "studio_factory.hpp"
#include "studio_options.hpp"
#include "unattended_run.hpp"

int main(int argc, char** argv) {
  // The options are read before any window system is touched: --help, --version and a bad
  // option answer without a display, and --offscreen chooses Qt's offscreen platform. Options of
  // Qt itself (-platform, -style, ...) are taken by QApplication and read again below.
  QStringList args;
  for (int i = 0; i < argc; ++i) args << QString::fromLocal8Bit(argv[i]);
  cubedagger::studio::StudioOptions options;
  try {
    options = cubedagger::studio::parse_options(args);
  } catch (const std::exception& e) {
    if (!cubedagger::studio::has_qt_option(args)) {
      std::fprintf(stderr, "cubedagger-studio: %s\n", e.what());
      return 2;
    }
  }
  if (options.help) {
    std::printf("%s", qPrintable(cubedagger::studio::usage()));
    return 0;
  }
  if (options.version) {
    std::printf("cubedagger-studio %s\n", CUBEDAGGER_VERSION);
    return 0;
  }
  if (options.offscreen || args.contains("--offscreen")) qputenv("QT_QPA_PLATFORM", "offscreen");

  QApplication app(argc, argv);
  QApplication::setOrganizationName("CubeDAgger");
  QApplication::setApplicationName("CubeDAgger Studio");
  QApplication::setApplicationVersion(CUBEDAGGER_VERSION);
  QApplication::setStyle(QStyleFactory::create("Fusion"));
  try {
    options = cubedagger::studio::parse_options(QApplication::arguments());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cubedagger-studio: %s\n", e.what());
    return 2;
  }
  // QT_QPA_PLATFORM=offscreen alone also means an unattended run (there is nobody to click).
  const bool unattended = options.offscreen || options.unattended || options.measure_s > 0 ||
                          QApplication::platformName() == "offscreen";

  if (!options.replay_file.isEmpty()) return cubedagger::studio::run_replay(options, unattended);

  std::unique_ptr<QSettings> store =
      options.settings_file.isEmpty()
          ? std::make_unique<QSettings>()
          : std::make_unique<QSettings>(options.settings_file, QSettings::IniFormat);
  // One studio per settings file: a second one would drive the same devices and overwrite the
  // first one's settings. (QSettings keeps its own FILE.lock for writing; this one is held for
  // the whole run.)
  QDir().mkpath(QFileInfo(store->fileName()).absolutePath());  // a first start
  QLockFile lock(store->fileName() + QStringLiteral(".instance"));
  lock.setStaleLockTime(0);  // a crashed studio's lock is recognised by its dead process id
  if (!lock.tryLock(200) && lock.error() == QLockFile::LockFailedError) {
    qint64 pid = 0;
    QString host, name;
    lock.getLockInfo(&pid, &host, &name);
    const QString text =
        QStringLiteral(
            "another CubeDAgger Studio (process %1 on %2) is running on the settings %3: switch to "
            "that window, or start this one with --settings OTHER.ini")
            .arg(pid)
            .arg(host, store->fileName());
    std::fprintf(stderr, "cubedagger-studio: %s\n", qPrintable(text));
    if (!unattended) QMessageBox::critical(nullptr, QStringLiteral("CubeDAgger Studio"), text);
    return 1;
  }
  cubedagger::studio::StudioFactory factory;
  factory.set_scene_fps(options.scene_fps);
  cubedagger::ui::MainWindow window(factory, *store);
  window.show();
  if (unattended) {
    // Nobody is there to answer: questions take their first answer.
    window.set_question_handler(
        [](const QString&, const QString&, const QStringList&) { return 0; });
    return cubedagger::studio::run_unattended(window, options);
  }

  // Interactive: start with the saved (or command-line) session.
  const cubedagger::ui::SessionSettings s =
      cubedagger::studio::with_command_line(window.settings(), options);
  window.start_session(s);
  return app.exec();
}
