#include "cubedagger/study/interrupt.hpp"

#include <signal.h>

#include <atomic>

namespace cubedagger::study {
namespace {

volatile sig_atomic_t g_signal = 0;
std::atomic<bool> g_installed{false};

void on_signal(int sig) {
  if (g_signal != 0) {
    // The second one: the user means it. Default action, re-raised.
    ::signal(sig, SIG_DFL);
    ::raise(sig);
    return;
  }
  g_signal = sig;
}

}  // namespace

void install_interrupt_handler() {
  if (g_installed.exchange(true)) return;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking read or sleep returns EINTR
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

bool interrupted() { return g_signal != 0; }

std::string interrupt_signal_name() {
  switch (g_signal) {
    case 0:
      return "";
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "signal " + std::to_string(int(g_signal));
  }
}

void reset_interrupt() { g_signal = 0; }

}  // namespace cubedagger::study
