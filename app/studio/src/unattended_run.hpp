#pragma once
// The unattended runs of cubedagger-studio: a whole session with the simulated expert driving
// (--offscreen, --unattended), periodic screenshots, the timing measurement (--measure), and
// the summary printed at the end.

#include "cubedagger/ui/main_window.hpp"
#include "studio_options.hpp"

namespace cubedagger::studio {

/// How long an unattended run may take before it fails: --timeout, or four times the planned
/// session's length at 30 Hz (teaching episodes and evaluations of `episode_steps` steps), at
/// least 1800 s.
double unattended_timeout_s(const StudioOptions& options, int episode_steps);

/// Unattended run in an existing window: starts the session, runs it to its end (or for
/// --measure seconds), writes screenshots, prints the summary to stdout. Returns the exit code.
int run_unattended(ui::MainWindow& window, const StudioOptions& options);

}  // namespace cubedagger::studio
