#pragma once
// cubedagger-studio --replay FILE: the replay window on its own.

#include "studio_options.hpp"

namespace cubedagger::studio {

/// --replay FILE: the replay window alone (no session, no devices). A file that cannot be
/// replayed is named with the problem and the fix on stderr (and in a message box when someone
/// is there to read it); exit code 1. Unattended (--offscreen) it opens, seeks to the last step,
/// prints what it read and ends.
int run_replay(const StudioOptions& options, bool unattended);

}  // namespace cubedagger::studio
