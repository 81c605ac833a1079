#pragma once
// Shared set-up of the GUI tests: a session of the small simulated task, settings in a
// temporary file (never the user's).

#include <QSettings>
#include <QTemporaryDir>
#include <memory>

#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/session_settings.hpp"

namespace cubedagger::test {

inline ui::SessionSettings small_pendulum(const QString& teacher = QStringLiteral("expert")) {
  ui::SessionSettings s;
  s.task = QStringLiteral("pendulum");
  s.method = QStringLiteral("C3");
  s.apply_method_defaults();
  s.teacher = teacher;
  s.heads = 4;
  s.hidden = QStringLiteral("16,16");
  s.batch_size = 16;
  s.rate_hz = 200;  // quick episodes
  s.episode_steps = 60;
  return s;
}

/// What a scooping robot's session with the studio's defaults says of its learning settings: its
/// departures from the paper, in full and in the short form.
inline const QString kScoopDepartures = QStringLiteral(
    "rate actions, beta-NLL 1, 10 passes per episode, sigma_bar 1, adaptive bias correction "
    "(departures from the paper)");
inline const QString kScoopDeparturesShort = QStringLiteral(
    "departures: rate, \u03b2-NLL 1, 10 passes, \u03c3\u0304 1, adaptive bias corr.");

}  // namespace cubedagger::test
