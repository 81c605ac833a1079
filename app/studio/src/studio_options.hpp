#pragma once
// Command-line options of cubedagger-studio: one QCommandLineParser table for parsing and for
// --help, and the session settings they put over the saved ones.

#include <QString>
#include <QStringList>
#include <cstdint>
#include <optional>

#include "cubedagger/ui/session_settings.hpp"

namespace cubedagger::studio {

struct StudioOptions {
  bool offscreen = false;   ///< no display: run a session unattended and print a summary
  bool unattended = false;  ///< the same on whatever display there is (demos, Xvfb)
  bool help = false;
  bool version = false;
  ui::SessionSettings session;  ///< overrides from the command line (on top of the saved ones)
  QStringList overridden;       ///< which fields the command line set
  int episodes = 5;             ///< unattended: teaching episodes
  int evaluate_every = 5;       ///< unattended: evaluate the agent alone after every N
  double measure_s = 0;         ///< > 0: run this long and print GUI and loop timing figures
  QString screenshot_dir;       ///< write PNGs of the main window here during the run
  double screenshot_every_s = 5;
  double display_hz = 60;
  double scene_fps = 30;  ///< the 3-D scene view's frame rate at most (0: off)
  double timeout_s = 0;   ///< unattended runs give up after this long; 0: unattended_timeout_s()
  /// Unattended runs end (exit code 1) this long after a pause that needs an operator began (a
  /// lost teacher, a protective stop): nobody is there to resume or release it.
  double pause_wait_s = 10;
  QString settings_file;         ///< an INI file instead of the user's settings
  QString replay_file;           ///< open this session file in the replay window (--replay)
  std::int64_t replay_seek = 0;  ///< the replay's first timeline position (--seek)
};

/// Parse argv (after QApplication took its own). Throws std::invalid_argument naming the bad
/// option and the fix.
StudioOptions parse_options(const QStringList& args);
QString usage();
/// Whether `args` hold an option of Qt itself (-platform, -style, ...), which QApplication
/// takes out of the arguments.
bool has_qt_option(const QStringList& args);

/// The session settings `saved` with every option given on the command line put over them. An
/// unknown method keeps its name and the saved thresholds: starting the session then reports it.
ui::SessionSettings with_command_line(ui::SessionSettings saved, const StudioOptions& options);

}  // namespace cubedagger::studio
