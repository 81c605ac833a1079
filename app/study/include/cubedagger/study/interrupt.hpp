#pragma once
// Ctrl-C (SIGINT) and SIGTERM for the command-line tool: the first one asks the running command
// to stop at its next step (it closes its files, marks what it was doing as interrupted and exits
// with 130); a second one ends the process at once. The handler is installed even when the shell
// started the process with SIGINT ignored (a background job), so Ctrl-C always works.

#include <stdexcept>
#include <string>

namespace cubedagger::study {

/// Install the handlers (idempotent).
void install_interrupt_handler();
/// True once SIGINT or SIGTERM arrived.
bool interrupted();
/// The signal's name ("SIGINT", "SIGTERM"), empty before one arrived.
std::string interrupt_signal_name();
/// For tests: forget a received signal.
void reset_interrupt();

/// Thrown by a command that stopped because of interrupted(); `guarded` returns 130 for it.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Exit code of an interrupted command (128 + SIGINT, as shells report it).
inline constexpr int kInterruptedExitCode = 130;

}  // namespace cubedagger::study
