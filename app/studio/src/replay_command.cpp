// cubedagger-studio --replay FILE: the replay window on its own.
#include "replay_command.hpp"

#include <QApplication>
#include <QMessageBox>
#include <cstdio>

#ifdef CUBEDAGGER_UI_HAS_REPLAY
#include "cubedagger/ui/replay_window.hpp"
#endif

namespace cubedagger::studio {

int run_replay(const StudioOptions& options, bool unattended) {
#ifdef CUBEDAGGER_UI_HAS_REPLAY
  ui::ReplayWindow window;
  if (!window.open(options.replay_file)) {
    const QString text = QStringLiteral("cannot replay: %1").arg(window.error_text());
    std::fprintf(stderr, "cubedagger-studio: %s\n", qPrintable(text));
    if (!unattended) QMessageBox::critical(nullptr, QStringLiteral("CubeDAgger Studio"), text);
    return 1;
  }
  if (options.replay_seek > 0 && !window.seek(options.replay_seek)) {
    std::fprintf(stderr, "cubedagger-studio: %s\n", qPrintable(window.error_text()));
    return 1;
  }
  if (unattended) {
    // Nobody watches: read the first and the last step, say what was read, and end.
    const bool ok = window.seek(window.steps() - 1);
    std::printf("replayed '%s': %lld steps; last: %s; frame: %s; seek %.1f ms\n",
                qPrintable(options.replay_file), static_cast<long long>(window.steps()),
                qPrintable(window.position_text()), qPrintable(window.frame_text()),
                window.last_seek_ms());
    if (!ok) std::fprintf(stderr, "cubedagger-studio: %s\n", qPrintable(window.error_text()));
    return ok ? 0 : 1;
  }
  window.show();
  return QApplication::exec();
#else
  (void)unattended;
  std::fprintf(stderr,
               "cubedagger-studio: cannot replay '%s': this build cannot read session files "
               "(SQLite was not found at build time)\n",
               qPrintable(options.replay_file));
  return 1;
#endif
}

}  // namespace cubedagger::studio
